#version 450
// The probe: the airlight of arbitrary single rays with the renderer's own point_airlight
// (airlight.glsl), one invocation per ray. Each ray carries its geometry (tp, h, r0, d, s, r1), computed
// in f64 on the host: the probe measures the method, not the f32 rounding of a direction (which
// alone makes h uncertain by r0 * 6e-8).
// Its bindings (rays: ProbeRayGpu, results: float, the method's tables) are declared in the
// generated interface.glsl.
#include "interface.glsl"
#include "phase.glsl"
#include "airlight.glsl"

layout(local_size_x = PROBE_GROUP_SIZE) in;
layout(push_constant) uniform Count { uint count; } pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) return;
    ProbeRayGpu r = rays.data[i];
    vec4 g = r.geometry;
    vec3 a = point_airlight_geometry(g.x, g.y, g.z, g.w, r.end.x, r.end.y, vec3(r.medium.x), vec3(r.medium.y), vec3(r.medium.z));
    results.data[i] = a.x;
}
