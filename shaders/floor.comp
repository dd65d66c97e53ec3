#version 450
// The floor for any scatter pass: reads depth and writes colour, nothing else (brume bench).
#include "frame.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 1) uniform sampler2D depth_image;
layout(set = 0, binding = 5, rgba32f) uniform writeonly image2D out_image;

void main() {
    uvec2 px = gl_GlobalInvocationID.xy;
    if (px.x >= uint(frame.params.x) || px.y >= uint(frame.params.y)) return;
    float depth = texelFetch(depth_image, ivec2(px), 0).r;
    imageStore(out_image, ivec2(px), vec4(depth));
}
