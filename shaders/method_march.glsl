// march:N, the usual engine approach: N uniform midpoint steps along u of the distance form
//   A = sigma_s I sum e^{-sigma_t (u + r)} p(alpha) / r^2 du,  cos(alpha) = (tp - u) / r.
// Sky rays march to max(tp, 0) + 30 / sigma_t (e^{-30} is below f32's resolution of the sum).
vec3 method_airlight(float tp, float h, float r0, float d, float s, float r1, vec3 I, vec3 sigma_t, vec3 sigma_s) {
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
        for (int c = 0; c < channels; ++c) sum[c] += exp(-sigma_t[c] * (u + r)) * w;
    }
#ifdef GREY_MEDIUM
    sum = vec3(sum[0]);
#endif
    return sigma_s * I * sum * du;
}
