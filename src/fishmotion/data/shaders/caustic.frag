#version 330
#include water
// The caustics of the cached static scene at this frame's time, added (blend ONE, ONE) over its colour: the
// scene pass wrote each pixel's caustic weight and the world x, z of the surface it shows.
uniform sampler2D weight;
uniform sampler2D ground;
out vec4 f_colour;
void main() {
    ivec2 at = ivec2(gl_FragCoord.xy);
    f_colour = vec4(caustics(texelFetch(ground, at, 0).xy) * texelFetch(weight, at, 0).rgb, 0.0);
}
