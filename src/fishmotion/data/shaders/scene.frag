#version 330
// MATERIAL (1 sand, 2 grid lines on a floor or wall, 3 rock) and SPLIT (1: leave the caustics out and write what
// the caustic pass needs, see caustic.frag) are defined by the renderer, one program per combination.
#if MATERIAL == 3
#define SHININESS 0.05
#endif
#include water
uniform float grid_step;  // m, spacing of the floor grid / wall tiles
in vec3 v_world;
in vec3 v_normal;
in vec4 v_colour;
layout(location = 0) out vec4 f_colour;
#if SPLIT
layout(location = 1) out vec4 f_weight;  // caustic weight (rgb), a = 1 where caustics fall
layout(location = 2) out vec2 f_ground;  // world x, z of the surface seen
#endif

// A hash without sin(): a few multiplies, where sin() is a long polynomial on llvmpipe (Hoskins, "Hash without Sine")
float hash(vec2 p) {
    vec3 p3 = fract(vec3(p.xyx) * 0.1031);
    p3 += dot(p3, p3.yzx + 33.33);
    return fract((p3.x + p3.y) * p3.z);
}

float noise(vec2 p) {
    vec2 i = floor(p);
    vec2 f = fract(p);
    f = f * f * (3.0 - 2.0 * f);
    return mix(mix(hash(i), hash(i + vec2(1, 0)), f.x), mix(hash(i + vec2(0, 1)), hash(i + vec2(1, 1)), f.x), f.y);
}

void main() {
    vec3 n = normalize(v_normal);
    vec3 base = v_colour.rgb;
#if MATERIAL == 1  // sand: grains, blotches and ripples
    vec2 q = v_world.xz / grid_step;
    float grain = noise(q * 40.0);
    float blotch = noise(q * 3.0);
    float ripple = 0.5 + 0.5 * fast_sin(q.x * 9.0 + 2.0 * noise(q * 1.5));
    base *= 0.72 + 0.18 * blotch + 0.12 * grain + 0.08 * ripple;
#elif MATERIAL == 2  // grid lines on a floor or a wall
    vec2 g = abs(fract((abs(n.y) > 0.5 ? v_world.xz : (abs(n.x) > 0.5 ? v_world.zy : v_world.xy)) / grid_step) - 0.5);
    float line = smoothstep(0.47, 0.495, max(g.x, g.y));
    base = mix(base, base * 1.7, line);
#elif MATERIAL == 3  // rock: mottled
    vec2 r = v_world.xy + v_world.zx;
    base *= 0.65 + 0.35 * noise(r / grid_step * 12.0) + 0.15 * noise(r / grid_step * 50.0);
#endif
    vec3 lit, weight;
    underwater_parts(base, v_world, n, lit, weight);
#if SPLIT
    f_weight = vec4(weight, n.y > 0.0 ? 1.0 : 0.0);
    f_ground = v_world.xz;
#elif !WALLS
    lit += caustics(v_world.xz) * weight;  // walls are vertical: no caustics to pay for
#endif
    f_colour = vec4(lit, 1.0);
}
