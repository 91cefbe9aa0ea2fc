#version 330
// Skinned fish, one instanced draw per species. Each fish's 18 skin matrices (world node transform times inverse
// bind) sit in a float texture as 3 rows of a 3x4 affine matrix: texel (fish % 64) * 54 + joint * 3 + row, line fish / 64.
uniform mat4 view_proj;
uniform sampler2D skin;
uniform int first_fish;
in vec3 in_position;
in vec3 in_normal;
in vec4 in_colour;
in vec4 in_joints;
in vec4 in_weights;
out vec3 v_world;
out vec3 v_normal;
out vec4 v_colour;

mat3x4 joint(int fish, int j) {
    ivec2 at = ivec2((fish % 64) * 54 + j * 3, fish / 64);
    return mat3x4(texelFetch(skin, at, 0), texelFetch(skin, at + ivec2(1, 0), 0), texelFetch(skin, at + ivec2(2, 0), 0));
}

void main() {
    int fish = first_fish + gl_InstanceID;
    vec4 p = vec4(in_position, 1.0);
    vec3 world = vec3(0.0);
    vec3 normal = vec3(0.0);
    for (int k = 0; k < 4; ++k) {
        float w = in_weights[k];
        if (w > 0.0) {
            mat3x4 m = joint(fish, int(in_joints[k] + 0.5));
            world += w * (p * m);
            normal += w * (vec4(in_normal, 0.0) * m);
        }
    }
    v_world = world;
    v_normal = normal;
    v_colour = in_colour;
    gl_Position = view_proj * vec4(world, 1.0);
}
