// Phase functions of cos(alpha), alpha = 0 forward, normalised to 1 over the sphere.
// PHASE_MODEL (0 isotropic, 1 Henyey-Greenstein with PHASE_G, 2 Rayleigh, 3 Nishita hazy,
// 4 Nishita murky) is defined by the renderer; only the chosen one is compiled. PHASE_MODEL 5
// is the all-features variant (brume --no-prune): every model, chosen at run time from
// frame.phase.x with g = frame.phase.y.
#ifndef PHASE_MODEL
#error "PHASE_MODEL must be defined"
#endif

float phase(float c) {
    c = clamp(c, -1.0, 1.0);
#if PHASE_MODEL == 5
    int model = int(frame.phase.x);
    float g = frame.phase.y;
    float x = (1.0 + c) * 0.5;
    float x2 = x * x; float x4 = x2 * x2; float x8 = x4 * x4; float x16 = x8 * x8;
    if (model == 1) {
        float denom = 1.0 + g * g - 2.0 * g * c;
        return (1.0 - g * g) / (4.0 * PI * denom * sqrt(denom));
    }
    if (model == 2) return 3.0 / (16.0 * PI) * (1.0 + c * c);
    if (model == 3) return (1.0 + 9.0 * x8) / (8.0 * PI);
    if (model == 4) return (1.0 + 50.0 * x16 * x16) / (332.0 * PI / 33.0);
    return 1.0 / (4.0 * PI);
#elif PHASE_MODEL == 0
    return 1.0 / (4.0 * PI);
#elif PHASE_MODEL == 1
    const float g = PHASE_G;
    float denom = 1.0 + g * g - 2.0 * g * c;
    return (1.0 - g * g) / (4.0 * PI * denom * sqrt(denom));
#elif PHASE_MODEL == 2
    return 3.0 / (16.0 * PI) * (1.0 + c * c);
#elif PHASE_MODEL == 3
    float x = (1.0 + c) * 0.5;
    float x2 = x * x; float x4 = x2 * x2;
    return (1.0 + 9.0 * x4 * x4) / (8.0 * PI);
#elif PHASE_MODEL == 4
    float x = (1.0 + c) * 0.5;
    float x2 = x * x; float x4 = x2 * x2; float x8 = x4 * x4; float x16 = x8 * x8;
    return (1.0 + 50.0 * x16 * x16) / (332.0 * PI / 33.0);
#endif
}
