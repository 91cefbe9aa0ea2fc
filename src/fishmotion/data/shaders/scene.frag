#version 330
#include water
uniform float grid_step;  // m, spacing of the floor grid / wall tiles
in vec3 v_world;
in vec3 v_normal;
in vec4 v_colour;
out vec4 f_colour;

float hash(vec2 p) {
    return fract(sin(dot(p, vec2(127.1, 311.7))) * 43758.5453);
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
    int material = int(v_colour.a * 10.0 + 0.5);
    vec2 q = v_world.xz / grid_step;
    if (material == 1) {  // sand: grains, blotches and ripples
        float grain = noise(q * 40.0);
        float blotch = noise(q * 3.0);
        float ripple = 0.5 + 0.5 * sin(q.x * 9.0 + 2.0 * noise(q * 1.5));
        base *= 0.72 + 0.18 * blotch + 0.12 * grain + 0.08 * ripple;
    } else if (material == 2) {  // grid lines on a floor or a wall
        vec2 g = abs(fract((abs(n.y) > 0.5 ? v_world.xz : (abs(n.x) > 0.5 ? v_world.zy : v_world.xy)) / grid_step) - 0.5);
        float line = smoothstep(0.47, 0.495, max(g.x, g.y));
        base = mix(base, base * 1.7, line);
    } else if (material == 3) {  // rock: mottled
        vec2 r = v_world.xy + v_world.zx;
        base *= 0.65 + 0.35 * noise(r / grid_step * 12.0) + 0.15 * noise(r / grid_step * 50.0);
    }
    f_colour = vec4(underwater(base, v_world, n, material == 3 ? 0.05 : 0.0), 1.0);
}
