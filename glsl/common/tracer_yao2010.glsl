// The `yao2010` tracer: the baseline of Yao et al. (EGSR 2010) as the poster describes it. Every impostor runs
// the Szirmay-Kalos search from the ray origin (linear search in t with s = a t / (1 - t), a = |o - c|, then
// regula falsi); the nearest accepted hit over all impostors wins. Include from tracers.glsl.
#ifndef TRACER_YAO2010_GLSL
#define TRACER_YAO2010_GLSL

// Start of the linear search in t (GPU Gems 3, ch. 17).
const float YAO_T0 = 0.01;
// The parameterisation degenerates for an origin at the centre (a = 0): a is kept above this share of the
// scene radius.
const float YAO_MIN_SCALE = 0.05;

bool trace_yao2010(vec3 o, vec3 r, float s_min, out RayHit hit) {
    hit = RayHit(1e30, 0.0, 0.0, BVH_MISS);
    for (uint k = 0u; k < impostor_count(); ++k) {
        vec3 x = o - impostor_centre(k);
        float x_len = length(x);
        float along = x_len > 0.0 ? dot(x, r) / x_len : 0.0;
        // More steps for rays that head toward the centre, whose point seen from it sweeps more texels.
        uint steps = max(YAO_MIN_STEPS, uint(float(YAO_MAX_STEPS) * 0.5 * (1.0 - along)));
        SearchParam sp = SearchParam(SEARCH_T, max(x_len, YAO_MIN_SCALE * trace_scene_radius), 0.0, 1.0);
        RayHit h;
        if (impostor_search(k, o, r, sp, YAO_T0, 1.0, steps, SECANT_STEPS, s_min, h) && h.t < hit.t) hit = h;
    }
    return hit.triangle != BVH_MISS;
}

#endif
