"""RGB to yuv420p (BT.709, limited range) on the GPU, so a video writer reads back the encoder's planes directly.

One pass over the rendered picture (an RGBA8 texture, GL rows bottom up), a fragment per 8×2 block of pixels:
16 texel fetches give its 16 Y bytes and the U and V of its four 2×2 boxes (chroma centred between the pixels,
as swscale's). The Y bytes go out two to an integer component, one attachment per row of the block, so a
read-back row is a row of the Y plane; U and V are read straight into their planes. 1.5 bytes a pixel come
back instead of 3, laid out as yuv420p (Y, then U, then V, rows top first).

Cost on llvmpipe at 1280×720 (CPU): the pass ~2.4 ms, read-back ~0.3, interleaving the Y rows ~0.1, against
~1.9 ms to read the RGB picture back plus 3.5-6 ms for swscale's conversion. llvmpipe pays per fragment as well
as per fetch, which is why a fragment does 16 pixels: two passes (luma at four pixels a fragment, then chroma)
cost 5.2 ms. The shaders live here rather than in
``data/shaders`` because they belong to this read-back alone.
"""

from __future__ import annotations

import numpy as np

# BT.709: Y = Kr R + Kg G + Kb B; Cb = (B - Y) / 1.8556; Cr = (R - Y) / 1.5748; limited range 16-235 / 16-240
_COMMON = """
uniform sampler2D image;  // the picture, GL rows bottom up
const vec3 KY = vec3(0.2126, 0.7152, 0.0722) * (219.0 / 255.0);
const vec3 KU = vec3(-0.2126, -0.7152, 0.9278) / 1.8556 * (224.0 / 255.0);
const vec3 KV = vec3(0.7874, -0.7152, -0.0722) / 1.5748 * (224.0 / 255.0);
ivec2 last;  // the picture's last column and row: fetches of the padding past the right edge are clamped to it
vec3 pixel(ivec2 p) { return texelFetch(image, min(p, last), 0).rgb; }
"""

_VERTEX = """#version 330
// One triangle covering the viewport.
void main() {
    vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
"""

_FRAGMENT = """#version 330
""" + _COMMON + """
// One fragment per 8x2 block of pixels: its 16 Y bytes (integer texels, two bytes a component, so a row of the
// attachment is a row of the Y plane) and the 4 U and 4 V bytes of its 2x2 boxes.
layout(location = 0) out uvec4 f_top;     // Y of row 2 at.y (top first), columns 8 at.x … 8 at.x + 7
layout(location = 1) out uvec4 f_bottom;  // Y of row 2 at.y + 1
layout(location = 2) out vec4 f_u;        // U of chroma row at.y, columns 4 at.x … 4 at.x + 3
layout(location = 3) out vec4 f_v;
uvec4 luma(vec3 a[8]) {
    vec4 even = vec4(dot(KY, a[0]), dot(KY, a[2]), dot(KY, a[4]), dot(KY, a[6]));
    vec4 odd = vec4(dot(KY, a[1]), dot(KY, a[3]), dot(KY, a[5]), dot(KY, a[7]));
    return uvec4(even * 255.0 + 16.5) | (uvec4(odd * 255.0 + 16.5) << 8u);  // rounded, little-endian pairs
}
void main() {
    last = textureSize(image, 0) - 1;
    ivec2 at = ivec2(gl_FragCoord.xy);
    ivec2 p = ivec2(8 * at.x, last.y - 2 * at.y);
    vec3 t[8], b[8];
    for (int i = 0; i < 8; ++i) {
        t[i] = pixel(p + ivec2(i, 0));
        b[i] = pixel(p + ivec2(i, -1));
    }
    f_top = luma(t);
    f_bottom = luma(b);
    vec3 c0 = 0.25 * (t[0] + t[1] + b[0] + b[1]), c1 = 0.25 * (t[2] + t[3] + b[2] + b[3]);
    vec3 c2 = 0.25 * (t[4] + t[5] + b[4] + b[5]), c3 = 0.25 * (t[6] + t[7] + b[6] + b[7]);
    f_u = vec4(dot(KU, c0), dot(KU, c1), dot(KU, c2), dot(KU, c3)) + 128.0 / 255.0;
    f_v = vec4(dot(KV, c0), dot(KV, c1), dot(KV, c2), dot(KV, c3)) + 128.0 / 255.0;
}
"""


class Yuv420:
    """Converts a (width, height) RGBA8 picture texture to yuv420p planes; width and height even.

    Attachments are (width / 8, height / 2) texels, so rows are padded to a multiple of 8 pixels; the padding is
    cropped off when the width needs it (1280, 1920 … need none)."""

    def __init__(self, ctx, width: int, height: int):
        if width % 2 or height % 2:
            raise ValueError(f"yuv420p needs an even width and height, got {width}x{height}")
        self.ctx, self.width, self.height = ctx, int(width), int(height)
        self.grid = (-(-self.width // 8), self.height // 2)  # one fragment per 8x2 pixels
        self.prog = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        self.vao = ctx.vertex_array(self.prog, [])
        self.textures = [ctx.texture(self.grid, 4, dtype="u2") for _ in range(2)]
        self.textures += [ctx.texture(self.grid, 4) for _ in range(2)]
        self.fbo = ctx.framebuffer(self.textures)

    def convert(self, picture) -> np.ndarray:
        """(height * 3 / 2, width) uint8: Y rows, then U, then V (each width / 2 a row), as yuv420p lays them out.

        picture: the (width, height) texture to convert."""
        ctx = self.ctx
        ctx.disable(ctx.DEPTH_TEST | ctx.BLEND)
        picture.use(0)
        self.prog["image"] = 0
        self.fbo.use()
        self.vao.render(vertices=3)
        w, h = self.width, self.height
        padded = 8 * self.grid[0]  # bytes in a row of the Y attachments
        rows = np.empty((2, h // 2, padded), np.uint8)  # the even rows of Y, then the odd
        self.fbo.read_into(rows[0], components=4, attachment=0, alignment=1, dtype="u2")
        self.fbo.read_into(rows[1], components=4, attachment=1, alignment=1, dtype="u2")
        out = np.empty(w * h * 3 // 2, np.uint8)
        out[: w * h].reshape(h // 2, 2, w)[...] = rows[..., :w].transpose(1, 0, 2)
        chroma = out[w * h:].reshape(2, h // 2, w // 2)
        if padded == w:  # U and V straight into their planes
            for k in (0, 1):
                self.fbo.read_into(chroma[k], components=4, attachment=2 + k, alignment=1)
        else:
            for k in (0, 1):
                plane = np.frombuffer(self.fbo.read(components=4, attachment=2 + k, alignment=1), np.uint8)
                chroma[k] = plane.reshape(h // 2, padded // 2)[:, : w // 2]
        return out.reshape(h * 3 // 2, w)

    def release(self) -> None:
        for obj in (self.fbo, *self.textures, self.vao, self.prog):
            obj.release()
