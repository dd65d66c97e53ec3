// march:N, the usual engine approach: N uniform midpoint steps along u of the distance form
//   A = sigma_s sum e^{-sigma_t (u + r)} I(omega) p(alpha) / r^2 du,  cos(alpha) = (tp - u) / r,
// omega ∝ (u - tp) v - h h_hat (from the light to the point; sampled for profile lights).
// Sky rays march to max(tp, 0) + 30 / sigma_t (e^{-30} is below f32's resolution of the sum).
// march_sum's vl, hl (v and h_hat in the light's frame) and profile (< 0: none) serve profiles.
vec3 march_sum(float tp, float h, float d, vec3 sigma_t, vec3 vl, vec3 hl, int profile) {
    float st_min = min(sigma_t.r, min(sigma_t.g, sigma_t.b));
    float u_end = d < INF ? d : max(tp, 0.0) + 30.0 / max(st_min, 1e-4);
    float du = u_end / float(MARCH_N);
    vec3 sum = vec3(0.0);
    for (int i = 0; i < MARCH_N; ++i) {
        float u = (float(i) + 0.5) * du;
        float x = u - tp;
        float r2 = x * x + h * h;
        float r = sqrt(r2);
        float omc = x >= 0.0 ? (r + x) / r : h * h / ((r - x) * r);  // 1 - cos(alpha)
        float opc = x <= 0.0 ? (r - x) / r : h * h / ((r + x) * r);  // 1 + cos(alpha)
        float w = phase(-x / r, omc, opc) / r2;
#ifdef PROFILE_LIGHTS
        if (profile >= 0) w *= profile_at(profile, x * vl - h * hl);
#endif
        for (int c = 0; c < channels; ++c) sum[c] += exp(-sigma_t[c] * (u + r)) * w;
    }
#ifdef GREY_MEDIUM
    sum = vec3(sum[0]);
#endif
    return sum * du;
}

vec3 method_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 I, vec3 sigma_t, vec3 sigma_s) {
    return sigma_s * I * march_sum(tp, h, d, sigma_t, vec3(0.0), vec3(0.0), -1);
}

#ifdef PROFILE_LIGHTS
vec3 method_profile_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 vl, vec3 hl, int profile,
                             vec3 scale, vec3 sigma_t, vec3 sigma_s) {
    return sigma_s * scale * march_sum(tp, h, d, sigma_t, vl, hl, profile);
}
#endif
