// Pixel records (PIXEL_RECORDS): the airlight of a profile lamp fixed to the camera, read from
// its pixel's knots (methods/slices/records.rs; docs/method.md, "Pixel records for lamps fixed
// to the camera"). For such a lamp every view ray is the same in every frame; the host walked
// each one once, from the eye to infinity, and kept its running integral G (the airlight per
// unit sigma_s and intensity scale) at a few knots, with G's slope on each side. A frame reads G
// where its ray ends by the cubic Hermite between the two knots around it.
// pixel_heads (R32UI: per pixel its first knot and their count, from the lamp's record_heads)
// and pixel_knots (RGBA32F: psi, G, slope before, slope after) are declared in the generated
// interface.glsl; slice_lamps as for the slice tables.

const uint NO_PIXEL_RECORD = 0xffffffffu;

// The lamp's fields that a record's reading needs, from its SliceLampGpu (slice_lamp's texels
// 0, 7 and 8): e (lamp to eye), record_heads, record_steps.
struct RecordLamp {
    vec3 e;
    uint heads;
    uint steps;
};

RecordLamp record_lamp(int i) {
    RecordLamp r;
    r.e = uintBitsToFloat(texelFetch(slice_lamps, 9 * i).xyz);
    r.heads = texelFetch(slice_lamps, 9 * i + 7).w;
    r.steps = texelFetch(slice_lamps, 9 * i + 8).w;
    return r;
}

// G at psi on the pixel's ray. The last knot at or below psi is found by a binary search of
// fixed steps (the lamp's record_steps, halved to 1). A ray without light has no knots: it reads
// two knots that are not its own (the next ray's, or the two zero knots that end pixel_knots)
// and gives 0.
float pixel_record_read(RecordLamp r, uint pixel, float psi) {
    uint first = texelFetch(pixel_heads, int(r.heads + 2u * pixel)).x;
    uint count = texelFetch(pixel_heads, int(r.heads + 2u * pixel + 1u)).x;
    uint last = max(count, 2u) - 2u;  // the last stretch's first knot
    uint lo = 0u;
    for (uint step = r.steps; step > 0u; step >>= 1u) {
        uint k = lo + step;
        if (k <= last && texelFetch(pixel_knots, int(first + k)).x <= psi) lo = k;
    }
    vec4 a = texelFetch(pixel_knots, int(first + lo)), b = texelFetch(pixel_knots, int(first + lo + 1u));
    float h = b.x - a.x;
    float t = h > 0.0 ? clamp((psi - a.x) / h, 0.0, 1.0) : 1.0;
    float h00 = (2.0 * t - 3.0) * t * t + 1.0, h10 = ((t - 2.0) * t + 1.0) * t, h01 = (3.0 - 2.0 * t) * t * t, h11 = (t - 1.0) * t * t;
    float g = h00 * a.y + h10 * h * a.w + h01 * b.y + h11 * h * b.z;
    return count > 0u ? g : 0.0;
}

// The airlight of profile light i, which has a record, along the ray eye + u v (v unit), u in
// [0, d], at this invocation's pixel (the scatter pass's).
vec3 pixel_record_airlight(int i, RecordLamp r, vec3 eye, vec3 v, float d, vec3 sigma_s) {
    uvec2 px = gl_GlobalInvocationID.xy;
    vec3 x1 = eye + (d < INF ? d : 0.0) * v - frame.lights[i].position;
    // psi of the ray's end seen from the lamp; past every knot for the sky.
    float psi = d < INF ? safe_atan(length(cross(r.e, x1)), dot(r.e, x1)) : 4.0;
    float g = pixel_record_read(r, px.y * frame.width + px.x, psi);
    return sigma_s * frame.lights[i].intensity * g;
}

// The frame's lamps read from pixel records are evaluated apart from its other lights, so that
// a frame that mixes them with lamps read from the slice tables runs the slices' code for those
// alone (llvmpipe runs a loop body's code for every light it visits, masked or not: docs/method.md,
// "Mixed frames: pixel records beside slice tables"). light_order (R32UI, methods/slices/mod.rs,
// `light_order`): [0] their count n, [1, n] their indices, then the other lights' indices in
// order: the light loop's without culling (with culling, the tile lists leave them out).
uint recorded_lamp_count() {
    return texelFetch(light_order, 0).x;
}

// The light at `position` of the light loop without culling.
int unrecorded_light(uint position) {
    return int(texelFetch(light_order, int(1u + recorded_lamp_count() + position)).x);
}

// The airlight of every lamp read from pixel records along the pixel's ray.
vec3 recorded_lamps_airlight(vec3 eye, vec3 v, float d, vec3 sigma_s) {
    uint n = recorded_lamp_count();
    vec3 air = vec3(0.0);
    uint k = 0u;
    // (Tested at the end, as scatter.comp's light loops are.)
    if (k < n) do {
        int i = int(texelFetch(light_order, int(1u + k)).x);
        air += pixel_record_airlight(i, record_lamp(i), eye, v, d, sigma_s);
        ++k;
    } while (k < n);
    return air;
}
