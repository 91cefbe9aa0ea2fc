"""Milliseconds per frame of the renderer at 100, 1k and 10k fish at 1280×720, and the demo end to end.

    python benchmarks/render.py            # the table, then the full demo (20 s of video, about a minute)
    python benchmarks/render.py --quick    # the table and a 4 s demo
    python benchmarks/render.py --no-demo  # the table only

Each row renders frames of a real tank run (the fish posed by the simulation; paper-fig13 for 100 fish,
large-10k's tank for 1k and 10k) offscreen on this machine's OpenGL (Mesa llvmpipe on a CPU) and reads the
picture back, as the video writer does; milliseconds per frame, the median of ``--repeats``, all variants of a
row taking turns frame by frame; "CPU ms" is the process's CPU time per frame (llvmpipe's threads included), which
a busy machine does not inflate as it does wall time. "ms" is the renderer
as shipped: fish binned by size on screen into detail levels, skin matrices in NumPy, one texture upload, one
instanced draw per species and level, the static scene cached per camera with its caustics moved on 10 times a
second. Baselines measured in the same run: "per-fish loop", the same but one draw call per fish from a Python
loop; "full mesh", every fish with the full ~2500-triangle mesh; "caustics each frame", the caustic pass on
every frame; "scene each frame", the whole static scene redrawn every frame (what a moving camera costs).
Targets (issue 6): 100 fish ≥ 30 fps, 1k ≥ 15 fps; the demo made in no more than twice its running time.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

ROWS = ((100, "paper-fig13", 30.0), (1_000, "large-10k", 15.0), (10_000, "large-10k", None))
W, H = 1280, 720


def frames_of(n, scenario, count=4):
    from fishmotion import Recording
    from fishmotion.tank import load_scenario, tank_simulation

    sim = tank_simulation(load_scenario(scenario, fish=n, seconds=count / 30))
    rec = Recording()
    sim.run((count - 1) / 30, 30, [rec])
    return rec


def time_per_frame(render, frames, repeats):
    """Median wall-clock ms per frame of ``render`` over ``repeats`` frames (after one to warm up)."""
    return time_variants({"one": render}, frames, repeats)["one"][0]


def time_variants(renders, frames, repeats):
    """{name: (median wall ms, median CPU ms)} per frame, the variants taking turns frame by frame, so a burst of
    load on this shared machine hits them alike. CPU time is the whole process's (llvmpipe's threads included):
    what a frame costs, however busy the machine; wall time is what it takes."""
    for render in renders.values():
        render(frames[0])  # warm: shaders compiled, static scene drawn
    spent = {name: ([], []) for name in renders}
    for k in range(repeats):
        for name, render in renders.items():
            t0, c0 = time.perf_counter(), time.process_time()
            render(frames[k % len(frames)])
            spent[name][0].append(time.perf_counter() - t0)
            spent[name][1].append(time.process_time() - c0)
    return {name: (1000 * statistics.median(w), 1000 * statistics.median(c)) for name, (w, c) in spent.items()}


def per_fish_loop(renderer):
    """The baseline: one draw call per fish, first_fish set from Python (same shaders, meshes, bins, texture)."""
    import numpy as np

    def render(frame):
        fbo = renderer.draw(frame, fish=False)
        ctx, cam = renderer.ctx, renderer.camera
        ctx.enable(ctx.DEPTH_TEST)
        rows, counts = renderer.bins(frame, cam, W / H)
        renderer._uniforms(renderer.fish_prog, cam, W / H, frame.time)
        renderer.skin_rows[: len(rows)] = renderer.skin_matrices(frame, rows)
        renderer.skin.write(renderer.skin_rows.tobytes())
        renderer.skin.use(0)
        first = 0
        for (slot, level), count in zip(np.ndindex(*renderer.level_tris.shape), counts.tolist()):
            vao, n_solid, n_all = renderer.levels[slot][level]
            for i in range(first, first + count):  # the loop the renderer avoids
                renderer.fish_prog["first_fish"] = i
                ctx.enable(ctx.CULL_FACE)
                vao.render(vertices=n_solid, instances=1)
                ctx.disable(ctx.CULL_FACE)
                vao.render(vertices=n_all - n_solid, first=n_solid, instances=1)
            first += count
        return np.frombuffer(fbo.read(components=3, alignment=1), np.uint8)

    return render


class _Encoder:
    """libx264 as the MP4 writer sets it up, on one thread (so a frame's encoding is done when encode returns and
    its CPU time is its own), into memory."""

    def __init__(self):
        import io

        import av

        self.av, self.buf = av, io.BytesIO()
        self.container = av.open(self.buf, mode="w", format="mp4")
        self.stream = self.container.add_stream("libx264", rate=30)
        self.stream.width, self.stream.height, self.stream.pix_fmt = W, H, "yuv420p"
        self.stream.options = {"crf": "20", "preset": "ultrafast", "threads": "1"}

    def encode(self, frame):
        for packet in self.stream.encode(frame):
            self.container.mux(packet)


def writer_costs(rec, repeats):
    """CPU ms per frame of what the MP4 writer's background process does, by stage: "draw" (the frame into the
    framebuffer), "to planes" (the yuv420p planes read back, conversion included), "encode" (x264), and their
    total. "GPU YUV" is the writer as shipped (`Renderer.render_yuv420`, the planes handed to x264 as they are);
    "swscale" reads the RGB picture back and converts it with PyAV's reformatter, as the writer did before. The
    two take turns frame by frame, each with its own renderer and encoder; means over ``repeats`` frames (the
    caustic pass runs on every third)."""
    import av
    import numpy as np

    from fishmotion.render import Renderer

    reformatter = av.video.reformatter.VideoReformatter()

    def gpu(renderer):
        return lambda: av.VideoFrame.from_ndarray(renderer.yuv420(), format="yuv420p")

    def swscale(renderer):
        def planes():
            rgb = renderer.resolve.read(components=3, alignment=1)
            image = np.frombuffer(rgb, np.uint8).reshape(H, W, 3)[::-1]
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
            return reformatter.reformat(frame, format="yuv420p", dst_colorspace="itu709", dst_color_range="MPEG")
        return planes

    variants = {}
    for name, make in (("GPU YUV", gpu), ("swscale", swscale)):
        renderer = Renderer(rec.info, W, H)
        variants[name] = (renderer, make(renderer), _Encoder())
    spent = {name: {"draw": [], "to planes": [], "encode": [], "total": []} for name in variants}
    for k in range(repeats + 1):
        frame = rec.frames[k % len(rec.frames)]
        for name, (renderer, planes, encoder) in variants.items():
            c0 = time.process_time()
            renderer.draw(frame)
            renderer.ctx.finish()
            c1 = time.process_time()
            picture = planes()
            c2 = time.process_time()
            encoder.encode(picture)
            c3 = time.process_time()
            if k:  # the first frame warms up (shaders, static scene)
                for stage, spent_ms in (("draw", c1 - c0), ("to planes", c2 - c1), ("encode", c3 - c2),
                                        ("total", c3 - c0)):
                    spent[name][stage].append(1000 * spent_ms)
    for renderer, _, _ in variants.values():
        renderer.release()
    return {name: {stage: statistics.fmean(v) for stage, v in stages.items()} for name, stages in spent.items()}


def _col(times, name, width):
    return f"{times[name][0]:{width}.1f}" if name in times else f"{'—':>{width}}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 4 s demo instead of 20 s")
    ap.add_argument("--repeats", type=int, default=8)
    ap.add_argument("--no-demo", action="store_true", help="the table only")
    args = ap.parse_args()

    from fishmotion.render import Renderer
    from fishmotion.render.context import offscreen_context

    ctx = offscreen_context()
    print(f"OpenGL: {ctx.info['GL_RENDERER']} ({ctx.info['GL_VERSION']}), {W}x{H}, no MSAA (llvmpipe default)")
    print(f"{'fish':>6} {'triangles':>9} {'ms':>6} {'CPU ms':>6} {'fps':>5} {'per-fish loop':>13} {'full mesh':>10} "
          f"{'caustics each frame':>19} {'scene each frame':>16} {'target':>10}")
    for n, scenario, target in ROWS:
        rec = frames_of(n, scenario, count=12 if n <= 1000 else 4)  # 0.4 s: the caustics step 4 times
        shipped = Renderer(rec.info, W, H)
        variants = {"shipped": shipped.render, "loop": per_fish_loop(shipped)}
        others = [shipped]
        if n <= 1000:
            others.append(Renderer(rec.info, W, H, detail="full"))
            variants["full"] = others[-1].render
        others.append(Renderer(rec.info, W, H, caustic_fps=math.inf))  # a still camera's caustics every frame
        variants["caustics"] = others[-1].render
        others.append(Renderer(rec.info, W, H, static_refresh=1e-6))  # frame times differ: redrawn each frame
        variants["scene"] = others[-1].render
        if n > 1000:  # ten thousand fish: a few frames are enough
            variants.pop("loop")
        t = time_variants(variants, rec.frames, args.repeats if n <= 1000 else max(2, args.repeats // 3))
        triangles = shipped.triangles
        for r in others:
            r.release()
        ms, cpu = t["shipped"]

        verdict = "—" if target is None else ("met" if 1000 / ms >= target else "missed") + f" {target:g}"
        print(f"{n:6d} {triangles:9d} {ms:6.1f} {cpu:6.1f} {1000 / ms:5.1f} {_col(t, 'loop', 13)} "
              f"{_col(t, 'full', 10)} {_col(t, 'caustics', 19)} {_col(t, 'scene', 16)} {verdict:>10}", flush=True)

    rec = frames_of(100, "paper-fig13", count=30)  # 1 s: the caustics step 10 times, as in the demo
    costs = writer_costs(rec, 3 * args.repeats)
    print(f"\nMP4 writer's background process, 100 fish, CPU ms per frame (x264 on one thread, so each stage's "
          f"time is its own):\n{'':>8} " + " ".join(f"{stage:>9}" for stage in costs["GPU YUV"]))
    for name, stages in costs.items():
        print(f"{name:>8} " + " ".join(f"{v:9.1f}" for v in stages.values()))

    if args.no_demo:
        return
    import tempfile

    from fishmotion.render.demo import cost_profile, run_demo

    seconds = 4.0 if args.quick else 20.0
    with tempfile.TemporaryDirectory() as tmp:
        sim, writer, wall, _ = run_demo(Path(tmp) / "demo.mp4", seconds=seconds)
    print(f"\ndemo end to end: {seconds:g} s of 1280x720 video at 30 fps, 100 fish in paper-fig13: "
          f"made in {wall:.1f} s = {wall / seconds:.2f}x its running time (target ≤ 2x)")
    for name, spent, percent in cost_profile(sim.timings, writer.timings, wall):
        print(f"  {name:28} {spent:7.2f} s {percent:5.1f} %")
    cpu = writer.timings.get("cpu", 0.0)
    print(f"  background process CPU: {cpu:.1f} s, {1000 * cpu / max(writer.frames_written, 1):.1f} ms a frame")


if __name__ == "__main__":
    main()
