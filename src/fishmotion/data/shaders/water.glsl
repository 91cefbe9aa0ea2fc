// Underwater look shared by every surface: light from the surface, red absorbed with depth, caustics on what
// faces up, fog toward the water's colour with distance. Included after the #version line of each fragment shader.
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

float caustics(vec2 q) {
    q *= caustic_scale;
    float t = time * 0.9;
    float v = sin(q.x + t + 1.7 * sin(0.8 * q.y - 0.6 * t))
            + sin(1.1 * q.y - 0.8 * t + 1.5 * sin(0.9 * q.x + 0.5 * t))
            + sin(0.7 * (q.x + q.y) + 1.2 * t);
    float c = 1.0 - abs(v) / 3.0;
    return c * c * c * c * c * c;
}

vec3 underwater(vec3 base, vec3 p, vec3 n, float shininess) {
    vec3 l = light_dir;
    vec3 v = normalize(eye - p);
    float diffuse = max(dot(n, l), 0.0);
    float wrap = 0.5 + 0.5 * n.y;  // sky light from above, a little reaching the belly
    float spec = pow(max(dot(reflect(-l, n), v), 0.0), 24.0) * shininess;
    float depth = max(surface_y - p.y, 0.0);
    vec3 absorb = exp(-vec3(0.7, 0.16, 0.10) * depth);
    float c = caustics(p.xz) * max(n.y, 0.0) * 0.7;
    vec3 col = base * (0.45 * wrap + 0.9 * diffuse + c) * absorb + spec * absorb;
    float d = length(eye - p);
    float fog = 1.0 - exp(-fog_density * d);
    return mix(col, water_colour(-v), fog);
}
