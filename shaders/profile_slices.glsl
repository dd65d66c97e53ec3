// Profile lights by epipolar slice tables (the default method's profile lights), built for each
// frame on the host (crates/brume-render/src/methods/slices/build.rs; docs/method.md,
// "Profile lights: epipolar slices"). This file follows methods/slices/lookup.rs step by step.
//
// Seen from the lamp, the view ray at angle gamma from the lamp's direction runs along the
// half-circle omega(psi) = cos(psi) e + sin(psi) f of its slice (e: lamp to eye), psi from 0 (the
// eye) to pi - gamma (infinity), and
//   A = sigma_s scale / h e^{-sigma_t r0} int_0^psi1 w(psi; gamma) I(phi, psi) dpsi.
// The ray is cut at its crossings of the web's outer edges where the light may step (not at a
// dark edge, where a trimmed web's light ends: Profile::dark_sides); on each piece inside them:
// - a piece shorter than SLICE_SHORT_STEPS fine steps is walked through the web (cell_walk),
//   and so is an end region that a dark edge crosses;
// - up to psi_lim (short of the ray's end by a margin), the running integral N of the tables,
//   bilinear in (phi, gamma), plus the partial panel (the kernel's Legendre coefficients times
//   the fine moments of I); from the eye, the weighted mean of I times the exact weight of the
//   medium (tail.glsl); past the eye, each gamma row's integral scaled by the ratio of the ray's
//   kernel to the row's before the blend (slice_later_piece);
// - from psi_lim on, the end region's SLICE_END_CELLS cells graded towards infinity (cut to the
//   piece): on each, I's Legendre expansion to degree 2 (from its moments) against the kernel's
//   moments (the end table).
// Each is evaluated on both slices around the ray; where they disagree by more than
// SLICE_DISAGREEMENT (SLICE_DARK_DISAGREEMENT where a dark crossing lies in the ray's body), or
// the two gamma rows around it disagree on the weighted mean of I from the eye by more than
// L.row_disagreement, or the kernel falls by more than SLICE_STEEP_E_FOLDS over a panel where
// a piece past the eye begins, the ray is walked instead.
// slice_lamps, slice_floats and slice_uints are declared in the generated interface.glsl.
#include "tail.glsl"
#include "profile_cells.glsl"
#ifdef PIXEL_RECORDS
#include "pixel_records.glsl"
#endif

const int SLICE_MAX_CUTS = 10;

// The ray's crossings of the web's dark edges, from index 1 (global: GLSL
// passes arrays by value).
float slice_dark[SLICE_MAX_CUTS];
int slice_n_dark;

// Insertion sort of a[from .. n).
void slice_sort(inout float a[SLICE_MAX_CUTS], int from, int n) {
    for (int i = from + 1; i < n; ++i) {
        float v = a[i];
        int j = i - 1;
        while (j >= from && a[j] > v) { a[j + 1] = a[j]; --j; }
        a[j + 1] = v;
    }
}

// Compare-exchange for slice_sort8: a network of fixed indices keeps the eight values in
// registers (an insertion sort's dynamic indices made llvmpipe spill the array and gather it
// lane by lane).
#define SLICE_CX(i, j) { float lo_ = min(x[i], x[j]); x[j] = max(x[i], x[j]); x[i] = lo_; }

// The eight values ascending (Batcher's network, 19 compare-exchanges).
void slice_sort8(inout float x[8]) {
    SLICE_CX(0, 2) SLICE_CX(1, 3) SLICE_CX(4, 6) SLICE_CX(5, 7)
    SLICE_CX(0, 4) SLICE_CX(1, 5) SLICE_CX(2, 6) SLICE_CX(3, 7)
    SLICE_CX(0, 1) SLICE_CX(2, 3) SLICE_CX(4, 5) SLICE_CX(6, 7)
    SLICE_CX(2, 4) SLICE_CX(3, 5)
    SLICE_CX(1, 4) SLICE_CX(3, 6)
    SLICE_CX(1, 2) SLICE_CX(3, 4) SLICE_CX(5, 6)
}

// A line's two next crossings below theta_b, less origin, as stepping cuts (x[at], x[at + 1];
// INF where there is none or the line is dark). A dark line's crossings go to slice_dark instead
// (from slice_n_dark: SLICE_DARK_EDGES only).
void slice_line_crossings(vec2 roots, bool dark, float theta_b, float origin, inout float x[8], int at) {
    for (int r = 0; r < 2; ++r) {
        bool below = roots[r] < theta_b;
        x[at + r] = below && !dark ? roots[r] - origin : INF;
#ifdef SLICE_DARK_EDGES
        if (below && dark && slice_n_dark < SLICE_MAX_CUTS) slice_dark[slice_n_dark++] = roots[r] - origin;
#endif
    }
}

// Every theta - origin in (theta_a, theta_b) where the arc sin(theta) vl - cos(theta) hl crosses
// an outer edge of profile `index`'s web (`range`: profile_range; Profile::edge_crossings_by_kind):
// the crossings of the edges where the light may step come back in x, those of the dark edges
// are appended to slice_dark (SLICE_DARK_EDGES; from slice_n_dark), each list sorted. A web has
// two plane lines and two cone lines at its edge, each crossed at most twice by the half circle,
// so x holds at most eight, ascending, INF after the last; their count is returned. (Sorted in
// registers by slice_sort8, and copied by the caller with fixed indices.) The plane lines and
// the cone lines are separate loops, each root found once per line: llvmpipe would run both
// kinds' root finding for every line, masked.
int profile_edge_crossings(int index, vec4 range, vec3 vl, vec3 hl, float theta_a, float theta_b, float origin, out float x[8]) {
    ProfileEntry e = profile_dir.data[index];
    int system = profile_system(e);
    vec3 axis;
    int plane_list;
    web_geometry(system, axis, plane_list);
    vec2 hs = range.xy, vs = range.zw;
    vec2 planes = plane_list == 0 ? hs : vs;
    vec2 cones = plane_list == 0 ? vs : hs;
    // The lines' bits in e.dark (1, 2: first and last h line; 4, 8: first and last v line).
    int plane_bit = plane_list == 0 ? 0 : 2, cone_bit = 2 - plane_bit;
    int from_dark = slice_n_dark;
    // Planes through the axis: roots base + pi k of (vl . m) sin(theta) - (hl . m) cos(theta) = 0.
    // (A full turn has no plane edge; next_plane_root is INF where the arc lies in the plane.)
    bool full_turn = planes.y - planes.x >= 2.0 * PI - 1e-5;
    for (int k = 0; k < 2; ++k) {
        float first = full_turn ? INF : next_plane_root(plane_normal(system, planes[k]), vl, hl, theta_a);
        slice_line_crossings(vec2(first, first + PI), ((e.dark >> uint(plane_bit + k)) & 1u) != 0u, theta_b, origin, x, 2 * k);
    }
    // Cones about the axis: omega . axis = R sin(theta - phi) = c, two roots a turn apart each.
    float A_axis = dot(vl, axis), B_axis = dot(hl, axis);
    float R_axis = length(vec2(A_axis, B_axis));
    float phi_axis = safe_atan(B_axis, A_axis);
    for (int k = 0; k < 2; ++k) {
        float c = cones[k];
        bool pole = system == 2 ? (c <= 0.0 || c >= PI - 1e-6) : abs(c) >= 0.5 * PI - 1e-6;
        vec2 roots = pole ? vec2(INF) : next_roots(R_axis, phi_axis, cone_value(system, c), theta_a);
        slice_line_crossings(roots, ((e.dark >> uint(cone_bit + k)) & 1u) != 0u, theta_b, origin, x, 4 + 2 * k);
    }
    slice_sort8(x);
#ifdef SLICE_DARK_EDGES
    slice_sort(slice_dark, from_dark, slice_n_dark);
#endif
    int found = 0;
    for (int k = 0; k < 8; ++k) found += x[k] < INF ? 1 : 0;
    return found;
}

// Where a ray falls in one lamp's tables.
struct SlicePlace {
    int j0, j1;     // the slices around phi
    float wj;
    int k0;         // the gamma rows around gamma
    float wk;
    int r0;         // the end table's rows
    float wr;
    float gamma;
    // sin(g / 2), cos(g / 2) and sin(g) for g = gamma and the gammas of rows k0, k0 + 1
    // (slice_kernel_ratios).
    vec3 half_sin, half_cos, sin_g;
    float psi_lim;  // the body serves psi <= psi_lim
    bool unconverged;  // in a base cell whose refinement did not converge (SLICE_UNCONVERGED_CELL)
};

// Lamp i's tables (SliceLampGpu of gpu/layout.rs, 144 bytes, in its field order): nine RGBA32UI
// texels of slice_lamps, a texel buffer rather than a storage buffer for the reason slice_f4
// gives.
SliceLampGpu slice_lamp(int i) {
    int at = 9 * i;
    SliceLampGpu L;
    uvec4 t = texelFetch(slice_lamps, at);
    L.e = uintBitsToFloat(t.xyz);
    L.r0 = uintBitsToFloat(t.w);
    t = texelFetch(slice_lamps, at + 1);
    L.b1 = uintBitsToFloat(t.xyz);
    L.gamma_lo = uintBitsToFloat(t.w);
    t = texelFetch(slice_lamps, at + 2);
    L.b2 = uintBitsToFloat(t.xyz);
    L.gamma_hi = uintBitsToFloat(t.w);
    t = texelFetch(slice_lamps, at + 3);
    L.c = uintBitsToFloat(t.xyz);
    L.end_span = uintBitsToFloat(t.w);
    L.n_offset = texelFetch(slice_lamps, at + 4);
    L.panel_offset = texelFetch(slice_lamps, at + 5);
    L.end_offset = texelFetch(slice_lamps, at + 6);
    t = texelFetch(slice_lamps, at + 7);
    L.fine_offset = t.x;
    L.cells_offset = t.y;
    L.slices = t.z;
    L.record_heads = t.w;
    t = texelFetch(slice_lamps, at + 8);
    L.gammas = t.x;
    L.row_disagreement = uintBitsToFloat(t.y);
    L.short_body = uintBitsToFloat(t.z);
    L.record_steps = t.w;
    return L;
}

// The float at index `at` of the lamps' tables (held as RGBA32F texels: see slice_f4).
float slice_f(uint at) {
    return texelFetch(slice_floats, int(at >> 2u))[at & 3u];
}

// The four floats from index `at`, a multiple of four: a fine or end-table node is one fetch.
// The tables are a texel buffer, not a storage buffer: on lavapipe a storage buffer's load is a
// loop over the group's invocations, component by component, about 1 000 instructions per vec4
// for a group of 8, and those loads were most of the end cells' cost (docs/method.md, "The
// slice tables as texel buffers").
vec4 slice_f4(uint at) {
    return texelFetch(slice_floats, int(at >> 2u));
}

// e^x - 1 and ln(1 + x) without cancellation for small x.
float slice_expm1(float x) {
    return abs(x) < 1e-2 ? x * (1.0 + x * (0.5 + x / 6.0)) : exp(x) - 1.0;
}

float slice_log1p(float x) {
    return abs(x) < 1e-2 ? x * (1.0 - x * (0.5 - x / 3.0)) : log(1.0 + x);
}

// The uint at index `at` of the lamps' base cells (slice_uints, R32UI texels).
uint slice_u(uint at) {
    return texelFetch(slice_uints, int(at)).x;
}

// gamma of a graded row coordinate x in [0, 1], and back (SliceFrame::gamma_at, gamma_row).
float slice_graded(SliceLampGpu L, float x) {
    return L.gamma_lo + (L.gamma_hi - L.gamma_lo) * slice_expm1(SLICE_GRADING * x) / slice_expm1(SLICE_GRADING);
}

float slice_ungraded(SliceLampGpu L, float gamma) {
    float f = clamp((gamma - L.gamma_lo) / (L.gamma_hi - L.gamma_lo), 0.0, 1.0);
    return slice_log1p(f * slice_expm1(SLICE_GRADING)) / SLICE_GRADING;
}

// The psi at which the kernel has fallen by e^-SLICE_NEGLIGIBLE_LOG from its value at the eye
// (c = sigma_t r0, a = sigma_t h = c sin gamma): T(gamma + psi) = T(gamma) + L / a, written
// without the tangent's pole.
float slice_kernel_end(float gamma, float c) {
    float s = sin(gamma), k = 1.0 + cos(gamma);
    float a = c * s;
    return 2.0 * safe_atan(a * s + SLICE_NEGLIGIBLE_LOG * k, a * k) - gamma;
}

// A trip count of 1 where `taken`, else 0, that the compiler cannot fold into an `if`. (On
// llvmpipe such a loop still runs once, masked, for a group of pixels that no lane of it enters,
// as an `if` would: docs/method.md, "Arrays at fixed indices, and one look-up per direction".)
int slice_trips(bool taken) {
    return taken ? 1 + min(int(frame.light_count), 0) : 0;
}

// c_min: sigma_t r0 of the channel with the thinnest fog (one psi_lim serves every channel).
SlicePlace slice_place(SliceLampGpu L, float gamma, float phi, float c_min) {
    SlicePlace p;
    float fc = phi / (2.0 * PI) * float(SLICE_BASE);
    int cell = int(floor(fc)) % SLICE_BASE;
    // The cell's level, and whether its refinement stopped unconverged (methods/slices/build.rs,
    // UNCONVERGED_CELL).
    uint level = slice_u(L.cells_offset + uint(SLICE_BASE + cell));
    p.unconverged = level >= SLICE_UNCONVERGED_CELL;
    int parts = 1 << int(level & (SLICE_UNCONVERGED_CELL - 1u));
    float fsub = (fc - floor(fc)) * float(parts);
    int sub = min(int(floor(fsub)), parts - 1);
    p.j0 = int(slice_u(L.cells_offset + uint(cell))) + sub;
    p.j1 = sub + 1 < parts ? p.j0 + 1 : int(slice_u(L.cells_offset + uint((cell + 1) % SLICE_BASE)));
    p.wj = fsub - float(sub);
    int rows = int(L.gammas);  // 64 for a far lamp, 32 otherwise (SliceLayout::for_extinction)
    float fk = clamp(slice_ungraded(L, gamma) * float(rows - 1), 0.0, float(rows - 1));
    p.k0 = min(int(floor(fk)), rows - 2);
    p.wk = fk - float(p.k0);
    float gamma_up = slice_graded(L, float(p.k0 + 1) / float(rows - 1));
    float gamma_lo = slice_graded(L, float(p.k0) / float(rows - 1));
    float dg = gamma_up - gamma_lo;
    p.psi_lim = max(PI - gamma_up - max(SLICE_MARGIN_STEPS * dg, SLICE_MIN_MARGIN), 0.0);
    // In dense fog the body runs on to where the kernel has died out, on the ray and on both rows
    // around it, where that lies clear of the upper row's end (methods/slices/lookup.rs,
    // LampSlices::place).
    // That point lies before pi - gamma_up - SLICE_MIN_MARGIN only if T(gamma_lo) + L / a <
    // cot(SLICE_MIN_MARGIN / 2) on the lower row, a = c_min sin(gamma_lo), which needs a >
    // L tan(SLICE_MIN_MARGIN / 2): dense fog. (A loop of 0 or 1 trips, slice_trips; its three
    // atan still run once, masked, in thin fog on llvmpipe.)
    for (int trips = slice_trips(c_min * sin(gamma_lo) >= SLICE_NEGLIGIBLE_LOG * tan(0.5 * SLICE_MIN_MARGIN)); trips > 0; --trips) {
        float dies_out = max(slice_kernel_end(gamma, c_min), max(slice_kernel_end(gamma_lo, c_min), slice_kernel_end(gamma_up, c_min)));
        if (p.psi_lim > 0.0 && dies_out > p.psi_lim && dies_out < PI - gamma_up - SLICE_MIN_MARGIN) p.psi_lim = dies_out;
    }
    float fr = slice_ungraded(L, gamma) * float(SLICE_END_GAMMAS - 1);
    p.r0 = min(int(floor(fr)), SLICE_END_GAMMAS - 2);
    p.wr = fr - float(p.r0);
    p.gamma = gamma;
    vec3 g3 = 0.5 * vec3(gamma, gamma_lo, gamma_up);
    p.half_sin = sin(g3);
    p.half_cos = cos(g3);
    p.sin_g = 2.0 * p.half_sin * p.half_cos;
    return p;
}

// The panel-local running moments of I at psi in panel m of slice j (cubic Hermite in the fine
// grid: the derivative of moment l is P_l(x) I).
vec3 slice_moments_at(SliceLampGpu L, int j, int m, float psi) {
    float dpsi = PI / float(SLICE_M);
    float u = clamp((psi / dpsi - float(m)) * float(SLICE_F), 0.0, float(SLICE_F));
    int i = min(int(floor(u)), SLICE_F - 1);
    float t = u - float(i);
    float step = dpsi / float(SLICE_F);
    float h00 = (2.0 * t - 3.0) * t * t + 1.0, h10 = ((t - 2.0) * t + 1.0) * t, h01 = (3.0 - 2.0 * t) * t * t, h11 = (t - 1.0) * t * t;
    uint a = L.fine_offset + uint(((j * SLICE_M + m) * (SLICE_F + 1) + i) * SLICE_FINE_VALUES);
    uint b = a + uint(SLICE_FINE_VALUES);
    float xa = 2.0 * float(i) / float(SLICE_F) - 1.0, xb = 2.0 * float(i + 1) / float(SLICE_F) - 1.0;
    vec4 va = slice_f4(a), vb = slice_f4(b);
    vec3 pa = vec3(1.0, xa, 1.5 * xa * xa - 0.5) * (step * va.w), pb = vec3(1.0, xb, 1.5 * xb * xb - 0.5) * (step * vb.w);
    return h00 * va.xyz + h10 * pa + h01 * vb.xyz + h11 * pb;
}

// The panel that holds psi.
int slice_panel(float psi) {
    return min(int(floor(psi / (PI / float(SLICE_M)))), SLICE_M - 1);
}

// The integrals over panel m up to psi of its Legendre polynomials P_0..P_2 (the running
// integral of w within the panel is the kernel's coefficients times these).
vec3 slice_unit(float psi, int m) {
    float dpsi = PI / float(SLICE_M);
    float x = clamp(2.0 * (psi / dpsi - float(m)) - 1.0, -1.0, 1.0);
    return vec3(x + 1.0, 0.5 * (x * x - 1.0), 0.5 * (x * x * x - x)) * (0.5 * dpsi);
}

// The kernel's panel m on the two gamma rows around the ray, one texel each (kernel_panels in
// methods/slices): x the tabulated W-hat at the panel's start, yzw its Legendre coefficients.
// (One fetch where a row's W-hat and coefficients were four: on lavapipe each is a gather.)
mat2x4 slice_kernel_panels(SliceLampGpu L, SlicePlace p, int ch, int m) {
    uint at = L.panel_offset[ch] + uint((p.k0 * SLICE_M + m) * 4);
    return mat2x4(slice_f4(at), slice_f4(at + uint(4 * SLICE_M)));
}

// W-hat on the two gamma rows around the ray: the running integral of w from the eye to psi.
vec2 slice_w_hat_rows(SliceLampGpu L, SlicePlace p, int ch, float psi) {
    int m = slice_panel(psi);
    mat2x4 k = slice_kernel_panels(L, p, ch, m);
    vec2 w = vec2(k[0].x, k[1].x);
    vec3 unit = slice_unit(psi, m);
    for (int l = 0; l < 3; ++l) w += vec2(k[0][l + 1], k[1][l + 1]) * unit[l];
    return w;
}

// The running integrals from the eye to psi <= psi_lim, channel ch, on each of the two gamma
// rows around the ray: F (of w I) on slices j0 and j1, and W-hat (of w).
struct SliceRows {
    vec2 f0;  // F on slice j0: rows k0, k0 + 1
    vec2 f1;  // F on slice j1
    vec2 w;   // W-hat
};

// (The kernel's coefficients are loaded once, for F and W-hat both.)
SliceRows slice_body_rows(SliceLampGpu L, SlicePlace p, int ch, float psi) {
    int m = slice_panel(psi);
    uint nb = L.n_offset[ch];
    SliceRows r;
    int rows = int(L.gammas);
    r.f0 = vec2(slice_f(nb + uint((p.j0 * rows + p.k0) * SLICE_M + m)), slice_f(nb + uint((p.j0 * rows + p.k0 + 1) * SLICE_M + m)));
    r.f1 = vec2(slice_f(nb + uint((p.j1 * rows + p.k0) * SLICE_M + m)), slice_f(nb + uint((p.j1 * rows + p.k0 + 1) * SLICE_M + m)));
    mat2x4 k = slice_kernel_panels(L, p, ch, m);
    r.w = vec2(k[0].x, k[1].x);
    vec3 d0 = slice_moments_at(L, p.j0, m, psi), d1 = slice_moments_at(L, p.j1, m, psi);
    vec3 unit = slice_unit(psi, m);
    for (int l = 0; l < 3; ++l) {
        vec2 c = vec2(k[0][l + 1], k[1][l + 1]);
        r.f0 += c * d0[l];
        r.f1 += c * d1[l];
        r.w += c * unit[l];
    }
    return r;
}

// (F on slice j0, F on slice j1, W-hat) blended between the gamma rows.
vec3 slice_rows_blend(SliceRows r, SlicePlace p) {
    return vec3(mix(r.f0.x, r.f0.y, p.wk), mix(r.f1.x, r.f1.y, p.wk), mix(r.w.x, r.w.y, p.wk));
}

// The log of the medium's part of slice_kernel_ratios (the phase functions' ratio left out;
// lookup.rs, kernel_exponent_gap), which alone sets how many parts a piece past the eye is read
// in.
vec2 slice_kernel_gaps(SlicePlace p, float c, float psi) {
    float sp = sin(0.5 * psi), cp = cos(0.5 * psi);
    vec3 co = p.half_cos * cp - p.half_sin * sp; // cos((g + psi) / 2)
    vec3 e = p.sin_g * sp / (co * p.half_cos);
    return clamp(c * (e.yz - e.x), -60.0, 60.0);
}

// w(psi; gamma) / w(psi; gamma_row) on the two rows around the ray (lookup.rs, kernel_ratio):
// the exponent sigma_t h (T(g + psi) - T(g)) = c sin(g) sin(psi/2) / (cos((g + psi)/2) cos(g/2))
// for each of the three angles, their differences taken before the exponential, held within
// +-60; the half angles' sines and cosines by the addition formulas (two sin/cos per call).
vec2 slice_kernel_ratios(SlicePlace p, float c, float psi) {
    float sp = sin(0.5 * psi), cp = cos(0.5 * psi);
    vec3 s = p.half_sin * cp + p.half_cos * sp;  // sin((g + psi) / 2)
    vec3 co = p.half_cos * cp - p.half_sin * sp; // cos((g + psi) / 2)
    vec3 ph;
    for (int k = 0; k < 3; ++k) ph[k] = phase(co[k] * co[k] - s[k] * s[k], 2.0 * s[k] * s[k], 2.0 * co[k] * co[k]);
    return exp(slice_kernel_gaps(p, c, psi)) * ph.x / ph.yz;
}

// int_a^b w I dpsi from the body for a piece that begins past the eye (0 < a < b <= psi_lim),
// on slices j0 and j1 (lookup.rs, LampSlices::later_piece: far along the ray the kernel changes
// by a quarter or more from one gamma row to the next, and a linear blend misses its curve).
// In equal parts, one per SLICE_LATER_PART_SPREAD of the spread of ln(kernel ratio) over the
// piece (its medium's part, slice_kernel_gaps), each with the ratio factored out at its middle;
// where that would take more than SLICE_LATER_MAX_PARTS, `walk` is set (the ray is walked).
// at_b: the rows at b; c = sigma_t r0 of the channel.
// The parts' sum, each row's r_q (F(x_q) - F(x_{q-1})) over parts q = 1..n from x_0 = a to
// x_n = b, is summed as r_n F(b) - r_1 F(a) + sum over q = 2..n of (r_{q-1} - r_q) F(x_{q-1}),
// so that each trip reads the rows once, at its part's start, and b's come from the caller.
// (A trip that also read them at its end, where it was not the last, read them a third time
// for a piece of one part: llvmpipe runs that read masked.)
vec2 slice_later_piece(SliceLampGpu L, SlicePlace p, int ch, float a, float b, SliceRows at_b, float c, inout bool walk) {
    vec2 spread = abs(slice_kernel_gaps(p, c, b) - slice_kernel_gaps(p, c, a));
    float want = ceil(max(spread.x, spread.y) / SLICE_LATER_PART_SPREAD);
    walk = walk || !(want <= float(SLICE_LATER_MAX_PARTS));
    int parts = int(clamp(want, 1.0, float(SLICE_LATER_MAX_PARTS)));
    vec2 sum0 = vec2(0.0), sum1 = vec2(0.0);  // per gamma row, on slices j0 and j1
    vec2 ratio_before = vec2(0.0);
    int q = 1;
    do {
        float lo = a + (b - a) * float(q - 1) / float(parts);
        float hi = q < parts ? a + (b - a) * float(q) / float(parts) : b;
        vec2 ratio = slice_kernel_ratios(p, c, 0.5 * (lo + hi));
        SliceRows at_lo = slice_body_rows(L, p, ch, lo);
        sum0 += (ratio_before - ratio) * at_lo.f0;
        sum1 += (ratio_before - ratio) * at_lo.f1;
        ratio_before = ratio;
        ++q;
    } while (q <= parts);
    sum0 += ratio_before * at_b.f0;
    sum1 += ratio_before * at_b.f1;
    return vec2(mix(sum0.x, sum0.y, p.wk), mix(sum1.x, sum1.y, p.wk));
}

// The panel totals of I's moments on slice j (the last fine node of panel m).
vec3 slice_panel_total(SliceLampGpu L, int j, int m) {
    return slice_f4(L.fine_offset + uint(((j * SLICE_M + m) * (SLICE_F + 1) + SLICE_F) * SLICE_FINE_VALUES)).xyz;
}

// Raw moments int I (psi - centre)^k dpsi, k = 0, 1, 2, of a piece of panel m whose
// panel-local Legendre moments are d: psi - centre = dc + hp x, x^2 = (2 P2 + 1) / 3.
vec3 slice_raw(vec3 d, int m, float centre) {
    float hp = 0.5 * PI / float(SLICE_M);
    float dc = (float(m) + 0.5) * (PI / float(SLICE_M)) - centre;
    return vec3(d[0], dc * d[0] + hp * d[1], dc * dc * d[0] + 2.0 * dc * hp * d[1] + hp * hp * (2.0 * d[2] + d[0]) / 3.0);
}

// int I (psi - centre)^k dpsi over [lo, hi] on slices j0 and j1 (the columns), from their
// moments at lo (ga0, ga1, in panel ma) and at hi (gb0, gb1, in panel mb), panel piece by panel
// piece. (One loop for both slices: llvmpipe runs every loop at least once, masked.)
mat2x3 slice_intensity_over(SliceLampGpu L, SlicePlace p, float lo, int ma, vec3 ga0, vec3 ga1, float hi, int mb, vec3 gb0, vec3 gb1) {
    float centre = 0.5 * (lo + hi);
    if (ma == mb) return mat2x3(slice_raw(gb0 - ga0, ma, centre), slice_raw(gb1 - ga1, ma, centre));
    mat2x3 out_m = mat2x3(slice_raw(slice_panel_total(L, p.j0, ma) - ga0, ma, centre) + slice_raw(gb0, mb, centre),
                          slice_raw(slice_panel_total(L, p.j1, ma) - ga1, ma, centre) + slice_raw(gb1, mb, centre));
    for (int m = ma + 1; m < mb; ++m) {
        out_m[0] += slice_raw(slice_panel_total(L, p.j0, m), m, centre);
        out_m[1] += slice_raw(slice_panel_total(L, p.j1, m), m, centre);
    }
    return out_m;
}

// The end table at s on its two gamma rows around the ray: int_0^s w s'^k ds', k = 0, 1, 2
// (Hermite in s), as the columns of a 2x3 matrix (slice_end_cell blends them).
mat2x3 slice_end_at(SliceLampGpu L, SlicePlace p, int ch, float s) {
    const int n = SLICE_END_NODES;
    float span = L.end_span;
    float u = min(sqrt(max(s / span, 0.0)) * float(n - 1), float(n - 1));
    int i = min(int(floor(u)), n - 2);
    float fa = float(i) / float(n - 1), fb = float(i + 1) / float(n - 1);
    float sa = span * fa * fa, sb = span * fb * fb;
    float t = clamp((s - sa) / (sb - sa), 0.0, 1.0);
    float step = sb - sa;
    float h00 = (2.0 * t - 3.0) * t * t + 1.0, h10 = ((t - 2.0) * t + 1.0) * t, h01 = (3.0 - 2.0 * t) * t * t, h11 = (t - 1.0) * t * t;
    mat2x3 rows;
    for (int r = 0; r < 2; ++r) {
        uint a = L.end_offset[ch] + uint(((p.r0 + r) * n + i) * SLICE_END_VALUES);
        vec4 va = slice_f4(a), vb = slice_f4(a + uint(SLICE_END_VALUES));
        float wa = va.y * step, wb = vb.y * step;
        rows[r] = vec3(h00 * va.x + h10 * wa + h01 * vb.x + h11 * wb,
                       h00 * va.z + h10 * wa * sa + h01 * vb.z + h11 * wb * sb,
                       h00 * va.w + h10 * wa * sa * sa + h01 * vb.w + h11 * wb * sb * sb);
    }
    return rows;
}

// The kernel's moments int w s^k ds over one end cell from the end table at its near and far
// edges, the two gamma rows blended (lookup.rs, end_cell_moments): the weight int w
// geometrically (near the ray's end the kernel changes with gamma like an exponential, and a
// linear blend was 1e-3 high), the higher moments with the linear blend's shape; linearly where
// either row's weight is not positive.
vec3 slice_end_cell(mat2x3 near, mat2x3 far, float wr) {
    vec3 a = near[0] - far[0], b = near[1] - far[1];
    vec3 linear = mix(a, b, wr);
    if (!(a.x > 0.0 && b.x > 0.0 && linear.x > 0.0)) return linear;
    return linear * (a.x * exp(wr * log(b.x / a.x)) / linear.x);
}

// int w I dpsi over one end cell of one slice, I fitted to degree 2 (its raw moments ii over
// [lo, hi]) against the kernel's moments (dw: int w s^k over the cell; sc: the cell's centre in s).
float slice_cell(vec3 ii, vec3 dw, float lo, float hi, float sc) {
    float fine_step = PI / float(SLICE_M * SLICE_F);
    float hl = 0.5 * (hi - lo);
    // psi - centre = sc - s.
    float w0 = dw[0];
    float w1 = sc * dw[0] - dw[1];
    float w2 = sc * sc * dw[0] - 2.0 * sc * dw[1] + dw[2];
    float total = ii[0] / (2.0 * hl) * w0;
    // A cell much shorter than the fine grid's step carries no shape of I.
    if (hi - lo > 0.25 * fine_step) total += 1.5 * ii[1] / (hl * hl) * w1 / hl;
    if (hi - lo > fine_step) total += 5.0 / (2.0 * hl) * (1.5 * ii[2] / (hl * hl) - 0.5 * ii[0]) * (1.5 * w2 / (hl * hl) - 0.5 * w0);
    return total;
}

// Edge c of the end region's cells in s = pi - gamma - psi (lookup.rs, end_cell_edge): graded
// towards the ray's end at infinity, the same for every depth.
float slice_end_cell_edge(float span, int c) {
    float f = 1.0 - float(c) / float(SLICE_END_CELLS);
    return span * f * f;
}

// The end cell that holds s (lookup.rs, end_cell_span), as a real index: s = span at 0, s = 0 at
// SLICE_END_CELLS.
float slice_end_cell_index(float span, float s) {
    return float(SLICE_END_CELLS) * (1.0 - sqrt(clamp(s / span, 0.0, 1.0)));
}

// int w I over the last end cell by the one-point rule of its kernel's moments dw (int w s^k
// over the cell): w's whole weight at its mean s (exact for I linear in s), I from the web on the
// ray's own arc (omega = sin(theta) v - cos(theta) h, theta = theta_end - s), the same for both
// slices. The cell is narrower than the tables' fine step, whose I cannot follow the light there
// (lookup.rs, direct_cell).
float slice_direct_cell(int profile, vec3 dw, float theta_end, vec3 vl, vec3 hl) {
    if (!(dw.x > 0.0)) return 0.0;
    float theta = theta_end - dw.y / dw.x;
    return dw.x * profile_at(profile, sin(theta) * vl - cos(theta) * hl);
}

// int_a^b w I dpsi cell by cell (a >= psi_lim) on slices j0 and j1: the end region's cells that
// [a, b] meets, each cut to it (a ray that ends short of infinity runs fewer cells). The
// kernel's moments and I's moments are taken once at each cell edge. The last cell (towards
// infinity) is read from the web itself (slice_direct_cell), the same for both slices.
vec2 slice_cells(SliceLampGpu L, SlicePlace p, int ch, float a, float b, int profile, float theta0, vec3 vl, vec3 hl) {
    float end = PI - p.gamma;
    float sa = end - a, sb = max(end - b, 0.0);
    float span = end - p.psi_lim;
    int first = clamp(int(floor(slice_end_cell_index(span, sa))), 0, SLICE_END_CELLS - 1);
    int last = clamp(int(ceil(slice_end_cell_index(span, sb))) - 1, first, SLICE_END_CELLS - 1);
    // The cells fitted from the tables.
    int last_fitted = min(last, SLICE_END_CELLS - 2);
    float dpsi = PI / float(SLICE_M);
    vec2 total = vec2(0.0);
    float s_prev = sa;
    mat2x3 w_prev = slice_end_at(L, p, ch, sa);
    if (first <= last_fitted) {
        int m_prev = min(int(floor(a / dpsi)), SLICE_M - 1);
        vec3 g0_prev = slice_moments_at(L, p.j0, m_prev, a), g1_prev = slice_moments_at(L, p.j1, m_prev, a);
        int c = first;
        do {  // (tested at the end: the piece loop in slice_profile_airlight)
            float s = c == last ? sb : slice_end_cell_edge(span, c + 1);
            float hi = end - s, lo = end - s_prev;
            mat2x3 w_here = slice_end_at(L, p, ch, s);
            int m_here = min(int(floor(hi / dpsi)), SLICE_M - 1);
            vec3 g0 = slice_moments_at(L, p.j0, m_here, hi), g1 = slice_moments_at(L, p.j1, m_here, hi);
            if (hi > lo) {
                vec3 dw = slice_end_cell(w_prev, w_here, p.wr);
                float sc = 0.5 * (s_prev + s);
                mat2x3 ii = slice_intensity_over(L, p, lo, m_prev, g0_prev, g1_prev, hi, m_here, g0, g1);
                total.x += slice_cell(ii[0], dw, lo, hi, sc);
                total.y += slice_cell(ii[1], dw, lo, hi, sc);
            }
            s_prev = s;
            w_prev = w_here;
            m_prev = m_here;
            g0_prev = g0;
            g1_prev = g1;
            ++c;
        } while (c <= last_fitted);
    }
    if (last == SLICE_END_CELLS - 1 && s_prev > sb) {
        float direct = slice_direct_cell(profile, slice_end_cell(w_prev, slice_end_at(L, p, ch, sb), p.wr), theta0 + end, vl, hl);
        total += vec2(direct);
    }
    return total;
}

// int_0^x w dpsi exactly (the tail table), relative to e^{-sigma_t r0}: a = sigma_t h, T from
// the eye's T0 to T(x) = tan((gamma + x) / 2).
float slice_weight_to(float a, float T0, float Tx) {
    float first = tail_R(a, T0);
    if (!(Tx < INF)) return first;
    float second = exp(-a * (Tx - T0)) * tail_R(a, Tx);
    return second > 0.5 * first ? segment_integral(a, T0, Tx - T0, true) : first - second;
}

// Whether the piece [a, b] is shorter than SLICE_SHORT_STEPS fine steps.
bool slice_short(float a, float b) {
    return b - a < SLICE_SHORT_STEPS * PI / float(SLICE_M * SLICE_F);
}

// Whether the piece [a, b] of a ray is walked rather than read from the tables: a short piece
// that begins before psi_lim (a short piece wholly in the end region is read by the end cells),
// or any piece of a ray wholly in the end region (no body at all). The fitted end cells,
// interpolated between slices, missed by up to 8 % where the whole arc is short and I turns
// fast along it (a lamp behind the eye, looked away from: issue 15's property test).
bool slice_walks(SlicePlace p, float a, float b) {
    return p.psi_lim <= 0.0 || (a < p.psi_lim && slice_short(a, b));
}

// Whether a dark crossing (slice_dark[1 .. slice_n_dark)) lies in the end region of the piece
// [a, b]: there the light ends (or begins) in a sliver that the end cells' fits misplace (the
// sharp spot's 10.5° edge, 5.9 % off), so that part is walked instead.
bool slice_walks_end(SlicePlace p, float a, float b) {
    bool walks = false;
#ifdef SLICE_DARK_EDGES
    float from = max(a, p.psi_lim);
    for (int k = 1; k < slice_n_dark; ++k) walks = walks || (slice_dark[k] > from && slice_dark[k] < b);
#endif
    return walks;
}

// Whether the piece [a, b] is short and wholly in the end region, where the end cells read it
// (slice_walks).
bool slice_short_end_piece(SlicePlace p, float a, float b) {
    return a >= p.psi_lim && slice_short(a, b);
}

// Whether the piece [a, b] has a body and is shorter than the lamp's short length (a far lamp's
// pieces within a panel: lookup.rs, is_short_body_piece; 0 for other lamps).
bool slice_short_body_piece(SliceLampGpu L, SlicePlace p, float a, float b) {
    return a < p.psi_lim && b - a < L.short_body;
}

// How far apart the ray's two slices may be before it is walked: SLICE_DARK_DISAGREEMENT where
// they lie in a cell whose refinement did not converge, where a dark crossing lies in its body
// (from the eye to psi_lim), where each slice's light ends
// moves faster than linearly with phi near a grazing crossing, or where a short piece is read
// by the end cells or, for a far lamp, by the body (`short_piece`: it begins or ends at the
// ray's crossing of an edge and each slice's light at its own, a sliver that is a large share of
// so short a piece; lookup.rs, disagreement); SLICE_DISAGREEMENT elsewhere.
float slice_disagreement(SlicePlace p, bool short_piece) {
    bool dark_in_body = false;
#ifdef SLICE_DARK_EDGES
    for (int k = 1; k < slice_n_dark; ++k) dark_in_body = dark_in_body || (slice_dark[k] > 0.0 && slice_dark[k] < p.psi_lim);
#endif
    return p.unconverged || dark_in_body || short_piece ? SLICE_DARK_DISAGREEMENT : SLICE_DISAGREEMENT;
}

// Whether a piece (its midpoint w) lies inside the edges where the light may step (`range`:
// the web's, profile_range).
bool slice_piece_inside(int profile, vec4 range, vec3 w) {
    ProfileEntry e = profile_dir.data[profile];
#ifdef SLICE_DARK_EDGES
    uint open = e.dark;
#else
    uint open = 0u;
#endif
    return profile_range_covers(range, profile_angles(profile_system(e), w), open);
}

// Where the light of the piece [0, b] from the eye ends: the end of its last part between dark
// crossings that lies inside the web (`range`: its measured range, profile_range; b when it
// crosses none). The exact weight of the medium is matched to the tables' there: beyond, the
// kernel has weight but no light.
float slice_light_end(int profile, vec4 range, ProfileRay g, float theta0, float b) {
    if (slice_n_dark == 1) return b;
    int system = profile_system(profile_dir.data[profile]);
    float lo = 0.0, end = -1.0;
    for (int k = 1; k <= slice_n_dark; ++k) {
        float hi = k < slice_n_dark ? slice_dark[k] : b;
        if (!(hi > lo && hi <= b)) continue;
        float mid = theta0 + 0.5 * (lo + hi);
        if (profile_range_covers(range, profile_angles(system, sin(mid) * g.vl - cos(mid) * g.hl), 0u)) end = hi;
        lo = hi;
    }
    return end < 0.0 ? b : end;
}

// The airlight of profile light i (see airlight.glsl for g).
vec3 method_profile_ray(int i, vec3 eye, vec3 v, ProfileRay g, vec3 sigma_t, vec3 sigma_s) {
    // (A lamp read from its pixel records is never here: the scatter pass reads it in a loop of
    // its own, pixel_records.glsl.)
    SliceLampGpu L = slice_lamp(i);
    float gamma = safe_atan(length(cross(v, L.e)), -dot(v, L.e));
    vec3 along = v + cos(gamma) * L.e;
    vec3 f = length(along) > 0.0 ? normalize(along) : L.b1;
    float phi = safe_atan(dot(f, L.b2), dot(f, L.b1));
    if (phi < 0.0) phi += 2.0 * PI;
    vec3 x1 = eye + g.d * v - frame.lights[i].position;
    float psi1 = g.d < INF ? safe_atan(length(cross(L.e, x1)), dot(L.e, x1)) : PI - gamma;
    SlicePlace p = slice_place(L, gamma, phi, min(min(sigma_t.x, sigma_t.y), sigma_t.z) * g.r0);
    int profile = int(frame.lights[i].profile);
    // The ray's crossings of the web's outer edges (theta = psi + theta0).
    float theta0 = safe_atan(-g.tp, g.h);
    // The pieces lie between the crossings of the edges where the light may step; the tables
    // are read through a dark edge (beyond it the continued web is 0, and each of the two slices
    // around the ray ends its light at its own crossing: a cut at the ray's would cut one short).
    // (The dark edges' crossings: only where SLICE_DARK_EDGES is compiled in, for a scene with
    // a profile that has dark edges.)
    slice_n_dark = 1;
    ProfileEntry entry = profile_dir.data[profile];
    vec4 web_range = profile_range(int(entry.offset), int(entry.nh), int(entry.nv));
    float crossings[8];
    int n_cuts = 2 + profile_edge_crossings(profile, web_range, g.vl, g.hl, theta0, theta0 + psi1, theta0, crossings);
    // 0, the crossings, then psi1 (also in the places after the last crossing: fixed indices).
    float cuts[SLICE_MAX_CUTS];
    cuts[0] = 0.0;
    for (int k = 0; k < 8; ++k) cuts[1 + k] = crossings[k] < INF ? crossings[k] : psi1;
    cuts[SLICE_MAX_CUTS - 1] = psi1;
    float T0 = eye_T(g.tp, g.h, g.r0);
    // The pieces inside the web's stepping edges, gathered first: most rays have 3 or 5 pieces
    // of which one is inside (the headlamp pair), and llvmpipe runs a loop's whole body for a
    // group of pixels as long as any of them is in it, skipped pieces too.
    float inside_a[SLICE_MAX_CUTS - 1], inside_b[SLICE_MAX_CUTS - 1];
    int n_inside = 0;
    int cut = 0;
    if (n_cuts > 1) do {  // (tested at the end: the piece loop below)
        float a = cuts[cut], b = cuts[cut + 1];
        float mid = theta0 + 0.5 * (a + b);
        if (b > a && slice_piece_inside(profile, web_range, sin(mid) * g.vl - cos(mid) * g.hl)) {
            inside_a[n_inside] = a;
            inside_b[n_inside++] = b;
        }
        ++cut;
    } while (cut + 1 < n_cuts);
    // The ray's integral from each of its two neighbouring slices' tables (walked pieces below).
    vec3 from_j0 = vec3(0.0), from_j1 = vec3(0.0);
    // Whether the weighted mean of I on the piece from the eye differs between the two gamma
    // rows around the ray by more than L.row_disagreement, or the kernel is too steep for
    // the body at the start of a piece past the eye (see below).
    bool rows_disagree = false;
    bool short_piece = false;  // a short piece read by the end cells, or a far lamp's by the body (slice_disagreement)
    // (The loops over pieces and channels test their condition at the end: llvmpipe leaves a
    // loop only at its end, so a for loop runs its body once more with every lane masked off;
    // scatter.comp, the light loops.)
    int piece = 0;
    if (n_inside > 0) do {
        float a = inside_a[piece], b = inside_b[piece];
        ++piece;
        if (slice_walks(p, a, b)) continue;
        short_piece = short_piece || slice_short_end_piece(p, a, b) || slice_short_body_piece(L, p, a, b);
        float b_body = min(b, p.psi_lim);
        float a_cells = max(a, p.psi_lim);
        // The end region is walked below where a dark edge crosses it.
        bool walk_end = slice_walks_end(p, a, b);
        float light_end = b_body;
#ifdef SLICE_DARK_EDGES
        if (a == 0.0 && slice_n_dark > 1) light_end = slice_light_end(profile, web_range, g, theta0, b_body);
#endif
        int ch = 0;
        do {
            vec2 part = vec2(0.0);
            if (b_body > a) {
                SliceRows r = slice_body_rows(L, p, ch, b_body);
                if (a == 0.0) {
                    // From the eye: the weighted mean of I times the exact weight, both taken
                    // where the light ends.
                    vec2 w_rows = light_end < b_body ? slice_w_hat_rows(L, p, ch, light_end) : r.w;
                    float ah = sigma_t[ch] * g.h;
                    float alpha = gamma + light_end;
                    float Tb = alpha < PI ? tan(0.5 * alpha) : INF;
                    float weight = slice_weight_to(ah, T0, Tb);
                    if (all(greaterThan(w_rows, vec2(0.0)))) {
                        // The weighted mean of I on each gamma row, for slices j0 and j1. It is
                        // blended between the rows, not its numerator and denominator apart
                        // (lookup.rs, interval_parts: found/coarse-sphere.toml).
                        vec2 m0 = r.f0 / w_rows, m1 = r.f1 / w_rows;
                        part += vec2(mix(m0.x, m0.y, p.wk), mix(m1.x, m1.y, p.wk)) * weight;
                        vec2 mean = mix(m0, m1, p.wj);
                        rows_disagree = rows_disagree || abs(mean.x - mean.y) > L.row_disagreement * max(abs(mean.x), abs(mean.y));
                    } else {
                        float wx = mix(w_rows.x, w_rows.y, p.wk);
                        if (wx > 0.0) part += slice_rows_blend(r, p).xy / wx * weight;
                    }
                }
                // A piece past the eye, as a loop of 0 or 1 trips (slice_trips).
                for (int trips = slice_trips(a > 0.0); trips > 0; --trips) {
                    part += slice_later_piece(L, p, ch, a, b_body, r, sigma_t[ch] * g.r0, rows_disagree);
                    // Where the kernel falls by more than SLICE_STEEP_E_FOLDS over a panel at the
                    // piece's start, neither the body's fit nor the kernel ratios follow it (dense
                    // fog: lookup.rs, kernel_too_steep): the ray is walked.
                    float Ta = tan(0.5 * (gamma + a));
                    rows_disagree = rows_disagree || sigma_t[ch] * g.h * 0.5 * (1.0 + Ta * Ta) * (PI / float(SLICE_M)) > SLICE_STEEP_E_FOLDS;
                }
            }
            if (b > a_cells && !walk_end) part += slice_cells(L, p, ch, a_cells, b, profile, theta0, g.vl, g.hl);
            from_j0[ch] += part.x;
            from_j1[ch] += part.y;
            ++ch;
        } while (ch < channels);
    } while (piece < n_inside);
    // Where the two slices around the ray disagree, their interpolation cannot be trusted (the
    // ray's slice grazes a cone edge of the beam, so that one neighbour sees light and the other
    // hardly any): the whole ray is walked instead (docs/method.md, "Rays that are walked
    // because their slices disagree").
    // So too where the two gamma rows disagree on the weighted mean of I from the eye: the
    // kernel's weight has moved along the ray between them (dense fog, sigma_t h >> 1), and
    // their blend no longer follows it ("Rays that are walked because their rows disagree");
    // and where the kernel is too steep for the body at the start of a piece past the eye.
    bool walk_all = rows_disagree || any(greaterThan(abs(from_j0 - from_j1), slice_disagreement(p, short_piece) * max(abs(from_j0), abs(from_j1))));
    vec3 total = walk_all ? vec3(0.0) : mix(from_j0, from_j1, p.wj);
    piece = 0;
    if (n_inside > 0) do {
        float a = inside_a[piece], b = inside_b[piece];
        ++piece;
        // The whole piece, or only its end region (slice_walks_end: not part of the two slices'
        // integrals above, so it does not enter their disagreement).
        bool whole = walk_all || slice_walks(p, a, b);
        if (!whole && !slice_walks_end(p, a, b)) continue;
        // (cell_walk passes through what lies outside the web.)
        float from = whole ? a : max(a, p.psi_lim);
#ifdef WALK_LIST
        // Left to the walk pass (walk_list.glsl), which adds it to the pixel scaled as below.
        walk_push(theta0 + from, theta0 + b);
#else
        total += cell_walk(theta0 + from, theta0 + b, g.tp, g.h, T0, sigma_t, g.vl, g.hl, profile);
#endif
    } while (piece < n_inside);
#ifdef GREY_MEDIUM
    total = vec3(total[0]);
#endif
#ifdef WALK_LIST
    // The list was full: the walk pass walks this light whole, tables and all.
    if (walk_overflow != WALK_NONE) return vec3(0.0);
#endif
    return profile_light_scale(frame.lights[i].intensity, g.h, g.r0, sigma_t, sigma_s) * total;
}
