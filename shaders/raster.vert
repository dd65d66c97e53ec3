#version 450
#include "interface.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec3 in_albedo;

layout(location = 0) flat out vec3 plane_point;
layout(location = 1) flat out vec3 normal;
layout(location = 2) flat out vec3 albedo;

void main() {
    plane_point = in_position;  // any vertex: all three lie on the triangle's plane
    normal = in_normal;
    albedo = in_albedo;
    gl_Position = frame.view_proj * vec4(in_position, 1.0);
}
