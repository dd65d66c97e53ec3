// Phase functions of cos(alpha), alpha = 0 forward, normalised to 1 over the sphere.
// PHASE_MODEL (0 isotropic, 1 Henyey-Greenstein with PHASE_G, 2 Rayleigh, 3 Nishita hazy,
// 4 Nishita murky) is defined by the renderer; only the chosen one is compiled. PHASE_MODEL 5
// is the all-features variant (brume --no-prune): every model, chosen at run time from
// frame.phase_model with g = frame.phase_g.
#ifndef PHASE_MODEL
#error "PHASE_MODEL must be defined"
#endif

// c = cos(alpha); omc = 1 - c and opc = 1 + c, given separately because near alpha = 0 (or pi)
// they cannot be formed from c in f32 without cancellation: HG's 1 + g^2 - 2 g c is written
// (1 - g)^2 + 2 g omc (g >= 0) or (1 + g)^2 - 2 g opc (g < 0), which lose nothing.
float hg(float g, float omc, float opc) {
    float denom = g >= 0.0 ? (1.0 - g) * (1.0 - g) + 2.0 * g * omc : (1.0 + g) * (1.0 + g) - 2.0 * g * opc;
    return (1.0 - g * g) / (4.0 * PI * denom * sqrt(denom));
}

float phase(float c, float omc, float opc) {
    c = clamp(c, -1.0, 1.0);
#if PHASE_MODEL == 5
    int model = int(frame.phase_model);
    float g = frame.phase_g;
    float x = opc * 0.5;
    float x2 = x * x; float x4 = x2 * x2; float x8 = x4 * x4; float x16 = x8 * x8;
    if (model == 1) return hg(g, omc, opc);
    if (model == 2) return 3.0 / (16.0 * PI) * (1.0 + c * c);
    if (model == 3) return (1.0 + 9.0 * x8) / (8.0 * PI);
    if (model == 4) return (1.0 + 50.0 * x16 * x16) / (332.0 * PI / 33.0);
    return 1.0 / (4.0 * PI);
#elif PHASE_MODEL == 0
    return 1.0 / (4.0 * PI);
#elif PHASE_MODEL == 1
    return hg(PHASE_G, omc, opc);
#elif PHASE_MODEL == 2
    return 3.0 / (16.0 * PI) * (1.0 + c * c);
#elif PHASE_MODEL == 3
    float x = opc * 0.5;
    float x2 = x * x; float x4 = x2 * x2;
    return (1.0 + 9.0 * x4 * x4) / (8.0 * PI);
#elif PHASE_MODEL == 4
    float x = opc * 0.5;
    float x2 = x * x; float x4 = x2 * x2; float x8 = x4 * x4; float x16 = x8 * x8;
    return (1.0 + 50.0 * x16 * x16) / (332.0 * PI / 33.0);
#endif
}

// The scale on which q(T) = 2 p / (1 + T^2) changes near T = 0 (Phase::segment_scale in
// brume-tables: the distance to q's nearest complex singularity, or the width of Nishita's peak),
// for tail.glsl's short-segment rule.
float phase_segment_scale() {
#if PHASE_MODEL == 5
    int model = int(frame.phase_model);
    float g = max(frame.phase_g, 0.0);
    return model == 1 ? (1.0 - g) / (1.0 + g) : model == 3 ? 0.25 : model == 4 ? 0.125 : 1.0;
#else
    return PHASE_SEGMENT_SCALE;
#endif
}
