// Airlight of a point light from the baked tail table (tail.glsl):
//   A = sigma_s I / h [ e^{-sigma_t r0} R(a, T0) - e^{-sigma_t (d + r1)} R(a, T1) ]
#include "tail.glsl"

// The table method (see airlight.glsl for the arguments).
vec3 method_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 I, vec3 sigma_t, vec3 sigma_s) {
    // T = (r + u - tp)/h at the two ends, each in the form that does not cancel.
    float T0 = tp > 0.0 ? h / (r0 + tp) : (r0 - tp) / h;
    bool finite_end = d < INF;
    float T1 = INF, dT = INF;
    if (finite_end) {
        r1 = max(r1, h);
        T1 = s >= 0.0 ? (r1 + s) / h : h / (r1 - s);
        // T1 - T0 = (r1 - r0 + d)/h = d (T0 + T1) / (r0 + r1), since r1 - r0 = d (d - 2 tp)/(r0 + r1):
        // no difference of near-equal numbers, even when the segment is a hair of a long ray.
        dT = d * (T0 + T1) / (r0 + r1);
    }
    // The geometric part depends on sigma_t alone: once for a grey medium (GREY_MEDIUM, set
    // when the three extinctions are equal), else per channel.
    vec3 per_h = vec3(0.0);  // (first - second) / h, per channel
    for (int c = 0; c < channels; ++c) {
        float st = sigma_t[c];
        float a = st * h;
        float e0 = exp(-st * r0);
        float first = e0 * tail_R(a, T0);
        float second = finite_end ? exp(-st * (d + r1)) * tail_R(a, T1) : 0.0;
        float seg = first - second;
        if (second > 0.5 * first) {
            seg = e0 * segment_integral(a, T0, dT);
        }
        per_h[c] = seg / h;
    }
#ifdef GREY_MEDIUM
    per_h = vec3(per_h[0]);
#endif
    return sigma_s * I * per_h;
}

