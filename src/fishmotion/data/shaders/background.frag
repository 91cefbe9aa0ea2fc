#version 330
#include water
uniform mat4 inv_view_proj;
in vec2 v_ndc;
layout(location = 0) out vec4 f_colour;
layout(location = 1) out vec4 f_weight;  // open water: no caustics
layout(location = 2) out vec2 f_ground;
void main() {
    vec4 far = inv_view_proj * vec4(v_ndc, 1.0, 1.0);
    vec3 dir = normalize(far.xyz / far.w - eye);
    f_colour = vec4(water_colour(dir), 1.0);
    f_weight = vec4(0.0);
    f_ground = vec2(0.0);
}
