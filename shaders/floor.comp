#version 450
// The floor for any scatter pass: reads depth and writes colour, nothing else (brume bench).
// It shares the scatter pass's interface (interface.glsl) and uses two of its bindings.
#include "interface.glsl"

layout(local_size_x = GROUP_SIZE, local_size_y = GROUP_SIZE) in;

void main() {
    uvec2 px = gl_GlobalInvocationID.xy;
    if (px.x >= frame.width || px.y >= frame.height) return;
    float depth = texelFetch(depth_image, ivec2(px), 0).r;
    imageStore(out_airlight, ivec2(px), vec4(depth));
}
