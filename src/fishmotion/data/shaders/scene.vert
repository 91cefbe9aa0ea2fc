#version 330
uniform mat4 view_proj;
in vec3 in_position;
in vec3 in_normal;
in vec4 in_colour;  // rgb, a = material: 0 plain, 1 sand, 2 tiled glass wall or floor grid, 3 rock
out vec3 v_world;
out vec3 v_normal;
out vec4 v_colour;

void main() {
    v_world = in_position;
    v_normal = in_normal;
    v_colour = in_colour;
    gl_Position = view_proj * vec4(in_position, 1.0);
}
