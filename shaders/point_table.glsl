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
        // Where the segment is short (second > first / 2) its integral comes from the 4- or
        // 16-point rule, not from the difference of the two tails. The rule is computed first:
        // where it is trusted (SEGMENT_TRUSTED_*) and gives less than half the tail at the eye,
        // the segment is short and the tail at the far end is not needed. The tails then come
        // from a loop of one trip or two: llvmpipe runs all of a shader's code for a group of
        // pixels, masked where no lane takes it, but a loop only for as many trips as its lanes
        // need, so a group whose lanes all end on the sky or on short segments reads the table
        // once (docs/culling.md, "Instructions counted").
        // Beyond the trusted region the rule is needed only where long segments' tails can
        // cancel (LONG_SEGMENTS_CANCEL: backward HG, Nishita's murky model); elsewhere such a
        // segment takes the difference, and its lane does not hold its group in the rule's loop
        // for 8 pairs.
        float rule = 0.0;
        bool rule_trusted = false;
        bool rule_needed = false;
        if (finite_end) {
            rule_trusted = dT <= SEGMENT_TRUSTED_OF_SCALE * segment_scale_at(T0) && a * dT <= SEGMENT_TRUSTED_EXPONENT;
            rule_needed = rule_trusted || LONG_SEGMENTS_CANCEL;
            rule = segment_integral(a, T0, dT, rule_needed);
        }
        float R0 = 0.0, R1 = 0.0;
        bool far_tail = finite_end;
        int ends = 1;
        int e = 0;
        do {
            float R = tail_R(a, e == 0 ? T0 : T1);
            if (e == 0) {
                R0 = R;
                far_tail = finite_end && !(rule_trusted && rule < 0.5 * R0);
                ends = far_tail ? 2 : 1;
            } else {
                R1 = R;
            }
            ++e;
        } while (e < ends);
        float first = e0 * R0;
        float second = far_tail ? exp(-st * (d + r1)) * R1 : 0.0;
        bool short_segment = finite_end && (!far_tail || (rule_needed && second > 0.5 * first));
        float seg = short_segment ? e0 * rule : first - second;
        per_h[c] = seg / h;
    }
#ifdef GREY_MEDIUM
    per_h = vec3(per_h[0]);
#endif
    return sigma_s * I * per_h;
}

