// The photon tracers behind one call (docs/ARCHITECTURE.md "Tracers"), chosen by TRACER (below):
//   bool trace_segment(vec3 o, vec3 r, float s_min, out RayHit hit);  // first hit, unit r
//   bool trace_path_segment(vec3 o, vec3 r, float s_min, bool blind, vec3 n, out RayHit hit);  // below
// With BVH_FALLBACK, the impostor tracers hand the BVH what their cubes cannot answer (docs/TRACERS.md "The BVH
// fallback"; they return TRACE_BVH): path segments after a delta event (trace_path_segment: focused light goes
// where no probe is placed), photons' first segments that no light's own map decides (emitters have none) and,
// for the fan, origins no probe sees or sees only edge-on, and rays that pass behind a silhouette where no other
// probe sees.
// (impostor hits need s > s_min, against self-intersection; the BVH's t > 0 is exact enough)
// `exact` is the BVH (bvh.glsl); `fan`, `yao2010` and `pyramid` search the impostors (impostors.glsl; the
// pyramid also their min pyramid at IMPOSTOR_PYRAMID_BINDING). Their parameters are
// specialization constants too, set by src/passes/photons.rs (TracerSettings). Include after impostors.glsl,
// and set trace_scene_radius before tracing.
#ifndef TRACERS_GLSL
#define TRACERS_GLSL

// TRACER, the tracer of this module, is defined by build.rs, which compiles a shader that includes this file once
// per tracer (the module `shader:name`): the others' code never reaches the driver.
#define TRACER_EXACT 0
#define TRACER_FAN 1
#define TRACER_YAO2010 2
#define TRACER_PYRAMID 3
#if !defined(TRACER) || TRACER < TRACER_EXACT || TRACER > TRACER_PYRAMID
#error "TRACER (0 exact, 1 fan, 2 yao2010, 3 pyramid) is defined by build.rs"
#endif

layout(constant_id = 0) const uint FAN_INTERVALS = 8u;
layout(constant_id = 1) const uint FAN_LEVELS = 4u;
layout(constant_id = 2) const float FAN_TOLERANCE = 0.05;
layout(constant_id = 3) const uint SEARCH_STEPS = 8u;
layout(constant_id = 4) const uint SECANT_STEPS = 6u;
layout(constant_id = 5) const uint YAO_MIN_STEPS = 10u;
layout(constant_id = 6) const uint YAO_MAX_STEPS = 30u;
layout(constant_id = 7) const uint BVH_FALLBACK = 1u;

// Radius of the scene's bounding sphere: the length scale of the searches' guards.
float trace_scene_radius = 1.0;

// Segments of this invocation the impostor tracers handed to the BVH, for the tracers' cost figures.
uint fallback_segments = 0u;

// What an impostor tracer answers: a hit, no hit, or the BVH's to decide (the fallback). The tracers return this
// rather than tracing the BVH themselves, so that a shader holds one BVH traversal and one copy of each tracer:
// drivers inline every call, and with a traversal at each of the tracers' exits lavapipe spent 4.5 s creating
// the photon pipeline.
const uint TRACE_MISS = 0u;
const uint TRACE_HIT = 1u;
const uint TRACE_BVH = 2u;

uint trace_answer(bool found) {
    return found ? TRACE_HIT : TRACE_MISS;
}

// Where the cubes cannot answer: the BVH's with the fallback, else a miss.
uint trace_unanswered() {
    return BVH_FALLBACK != 0u ? TRACE_BVH : TRACE_MISS;
}

#if TRACER == TRACER_FAN || TRACER == TRACER_PYRAMID
#include "tracer_fan.glsl"
#endif
#if TRACER == TRACER_YAO2010
#include "tracer_yao2010.glsl"
uint trace_impostors(vec3 o, vec3 r, float s_min, vec3 n, out RayHit hit) {
    return trace_answer(trace_yao2010(o, r, s_min, hit));
}
#elif TRACER == TRACER_FAN
uint trace_impostors(vec3 o, vec3 r, float s_min, vec3 n, out RayHit hit) { return trace_fan(o, r, s_min, n, hit); }
#elif TRACER == TRACER_PYRAMID
#include "tracer_pyramid.glsl"
uint trace_impostors(vec3 o, vec3 r, float s_min, vec3 n, out RayHit hit) {
    return trace_pyramid(o, r, s_min, n, hit);
}
#endif

// A segment of a photon's or a camera path; `blind`: the cubes are not placed to follow it (the path left a
// mirror or glass last, or it is a photon's first segment that no light's own map decides); `n`: the geometric
// normal of the surface the segment leaves (vec3(0) where none), which spares the fan's probe choice a fetch.
bool trace_path_segment(vec3 o, vec3 r, float s_min, bool blind, vec3 n, out RayHit hit) {
    hit = RayHit(0.0, 0.0, 0.0, BVH_MISS);
#if TRACER != TRACER_EXACT
    uint answer = BVH_FALLBACK != 0u && blind ? TRACE_BVH : trace_impostors(o, r, s_min, n, hit);
    // The tracers accept a triangle as geometry. A MASK or BLEND surface where it is not there (a ray through a
    // hole) is no hit: the BVH's to decide, or a miss without it. The header's flag (the scene has such
    // surfaces) is tested alone first: a uniform branch that lavapipe jumps over, where the lanes' mask of a
    // combined condition ran the test in every scene (fan and pyramid tracing a third slower on zdm2).
    if (impostor_header.y != 0u) {
        if (answer == TRACE_HIT && !triangle_covers(hit.triangle, hit.u, hit.v, o, r)) answer = trace_unanswered();
    }
    if (answer != TRACE_BVH) return answer == TRACE_HIT;
    ++fallback_segments;
#endif
    return trace_closest(o, r, 1e30, hit);
}

bool trace_segment(vec3 o, vec3 r, float s_min, out RayHit hit) {
    return trace_path_segment(o, r, s_min, false, vec3(0.0), hit);
}

#endif
