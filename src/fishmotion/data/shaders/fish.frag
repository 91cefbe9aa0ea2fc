#version 330
#define SHININESS 0.6
#include water
in vec3 v_world;
in vec3 v_normal;
in vec4 v_colour;
out vec4 f_colour;

void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;  // thin fins are seen from both sides
    vec3 base = 1.4 * pow(v_colour.rgb, vec3(1.0 / 2.2));  // linear mesh colours to sRGB, lifted to stand out
    f_colour = vec4(underwater(base, v_world, n), 1.0);
}
