// Underwater look shared by every surface: light from the surface, red absorbed with depth, caustics on what
// faces up, fog toward the water's colour with distance. Included after the #version line of each shader.
// llvmpipe runs both sides of every branch (it masks, it does not jump), so what only some surfaces need is
// chosen when the shader is compiled: SHININESS (a float; define it for a specular highlight) and, in the scene
// shader, MATERIAL and SPLIT (see scene.frag).
uniform vec3 eye;
uniform vec3 light_dir;     // toward the light, unit
uniform float surface_y;    // m, the water surface
uniform float fog_density;  // 1/m
uniform float caustic_scale;  // 1/m, spatial frequency of the caustic pattern
uniform float time;         // s

vec3 water_colour(vec3 dir) {
    // brighter and greener toward the surface, deep blue below
    float up = clamp(dir.y * 0.5 + 0.5, 0.0, 1.0);
    return mix(vec3(0.02, 0.13, 0.21), vec3(0.16, 0.50, 0.60), up * up);
}

// sin(x) to within 0.001: two parabolas, where llvmpipe's sin() is a long, exact polynomial
float fast_sin(float x) {
    x *= 0.15915494;  // turns
    x -= floor(x + 0.5);  // [-0.5, 0.5)
    float y = 8.0 * x - 16.0 * x * abs(x);
    return 0.225 * (y * abs(y) - y) + y;
}

float caustics(vec2 q) {
    q *= caustic_scale;
    float t = time * 0.9;
    float v = fast_sin(q.x + t + 1.7 * fast_sin(0.8 * q.y - 0.6 * t))
            + fast_sin(1.1 * q.y - 0.8 * t + 1.5 * fast_sin(0.9 * q.x + 0.5 * t))
            + fast_sin(0.7 * (q.x + q.y) + 1.2 * t);
    float c = 1.0 - abs(v) / 3.0;
    c *= c * c;
    return c * c;
}

// The surface's colour without its caustics (``lit``) and what a caustic of strength 1 adds to it (``weight``):
// the picture is lit + caustics(p.xz) * weight, so the caustics can be drawn later, over a cached scene.
void underwater_parts(vec3 base, vec3 p, vec3 n, out vec3 lit, out vec3 weight) {
    vec3 v = normalize(eye - p);
    float diffuse = max(dot(n, light_dir), 0.0);
    float wrap = 0.5 + 0.5 * n.y;  // sky light from above, a little reaching the belly
    float depth = max(surface_y - p.y, 0.0);
    vec3 absorb = exp(-vec3(0.7, 0.16, 0.10) * depth);
    vec3 col = base * (0.45 * wrap + 0.9 * diffuse) * absorb;
#ifdef SHININESS
    col += pow(max(dot(reflect(-light_dir, n), v), 0.0), 24.0) * SHININESS * absorb;
#endif
    float fog = 1.0 - exp(-fog_density * length(eye - p));
    lit = mix(col, water_colour(-v), fog);
    weight = base * absorb * (max(n.y, 0.0) * 0.7 * (1.0 - fog));
}

vec3 underwater(vec3 base, vec3 p, vec3 n) {
    vec3 lit, weight;
    underwater_parts(base, p, n, lit, weight);
    return lit + caustics(p.xz) * weight;
}
