#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
// The reference's light tracer: the paths the path tracer cannot find. A path from a punctual (delta) light whose
// first event is a delta one (a mirror or glass) reaches no emitter a path traced from the camera could hit, and
// its last vertex before the light is no place next-event estimation can connect from; so these paths, and only
// these, are traced here from the light and connected to the camera at every later non-delta vertex (Mitsuba's
// ptracer, restricted to them). A first event that is not a delta one ends the path: the path tracer counts it,
// so every path is counted once. Paths seen by the camera through a mirror or glass (L S+ ... S E) are left out:
// neither side can find them with a pinhole camera.
// One invocation traces one light path; a dispatch is one pass of the reference: size_sample.w light paths (as
// many as pixels, and at least 2^16: most end at their first hit, and a small image needs enough of them).
// Splats are summed in fixed point (64-bit integer atomics): the sums do not depend on the order of the adds, so
// the image is bit-identical for the same seed.

#define BVH_NODES_BINDING 5
#define BVH_TRIANGLES_BINDING 6
#define BVH_ALPHA_BINDING 31
#define TEXTURES_SRGB_BINDING 9
#define TEXTURES_LINEAR_BINDING 10
#include "scene.glsl"
#include "bsdf.glsl"
#include "lights.glsl"
#include "random.glsl"
#include "bvh.glsl"
#include "textures.glsl"
#include "scene_hits.glsl"
#include "reference.glsl"

layout(local_size_x = 64) in;

// Per pixel: the caustic paths' RGB (L S+ D E), then the other light-traced paths' RGB, each x SPLAT_SCALE.
layout(std430, binding = 7) buffer Splats { uint64_t splats[]; };
layout(std430, binding = 8) buffer RayCount { uint64_t ray_count; };

// Fixed point of the splat sums (src/passes/pathtrace.rs SPLAT_SCALE): 2^-20 is far below any splat that
// matters, and 2^44 of headroom holds a bright pixel's sum over millions of passes.
const float SPLAT_SCALE = 1048576.0;
// Decorrelates the light paths' random numbers from the camera paths' of the same pass.
const uint LIGHT_STREAM = 0x6c69676bu;

// Importance transport with shading normals (Veach 1997, 5.3.2): the particle's flux weight picks up
// |ns.wi| |ng.wo| / (|ng.wi| |ns.wo|) at every event from wi (toward the light) to wo.
float shading_correction(vec3 ns, vec3 ng, vec3 wi, vec3 wo) {
    return abs(dot(ns, wi)) * abs(dot(ng, wo)) / max(abs(dot(ng, wi)) * abs(dot(ns, wo)), 1e-7);
}

void splat(uint pixel, vec3 c, bool caustic) {
    uint base = 6u * pixel + (caustic ? 0u : 3u);
    for (uint k = 0u; k < 3u; ++k) {
        atomicAdd(splats[base + k], uint64_t(c[k] * SPLAT_SCALE + 0.5));
    }
}

void main() {
    // In rows of the dispatch's width (src/passes/pathtrace.rs LIGHT_PATHS_PER_ROW).
    uint path = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x + gl_GlobalInvocationID.x;
    uint light_count = pc.counts.x, max_segments = pc.counts.z;
    if (path >= pc.size_sample.w || light_count == 0u || max_segments < 3u) return;
    Rng rng = rng_seed(path, pc.size_sample.z, pc.counts.w ^ LIGHT_STREAM);
    float eps = pc.eye_epsilon.w;
    vec3 eye = pc.eye_epsilon.xyz;
    uint rays = 0u;

    // Emission: a light chosen uniformly, a direction (and for a directional light a point on the disc that covers
    // the scene) sampled uniformly; `scale` is the light's share over the sample's density.
    Light light = lights[min(uint(rng_next(rng) * float(light_count)), light_count - 1u)];
    uint type = light_type(light);
    vec3 origin, dir;
    float scale = float(light_count);
    float u1 = rng_next(rng), u2 = rng_next(rng);
    if (type == LIGHT_DIRECTIONAL) {
        dir = light.direction_range.xyz;
        vec3 t, b;
        basis(dir, t, b);
        float r = pc.bounds.w * sqrt(u1), phi = 2.0 * PI * u2;
        origin = pc.bounds.xyz - 2.0 * pc.bounds.w * dir + r * (cos(phi) * t + sin(phi) * b);
        scale *= PI * pc.bounds.w * pc.bounds.w;
    } else {
        // Point lights over the sphere, spot lights over their outer cone.
        float cos_min = type == LIGHT_SPOT ? light.cone_ortho.x : -1.0;
        float c = 1.0 - u1 * (1.0 - cos_min), s = sqrt(max(0.0, 1.0 - c * c)), phi = 2.0 * PI * u2;
        vec3 axis = type == LIGHT_SPOT ? light.direction_range.xyz : vec3(0.0, 1.0, 0.0);
        vec3 t, b;
        basis(axis, t, b);
        dir = normalize(c * axis + s * (cos(phi) * t + sin(phi) * b));
        origin = light.position_type.xyz;
        scale *= 2.0 * PI * (1.0 - cos_min);
    }

    RayHit rh;
    ++rays;
    if (trace_closest(origin, dir, 1e30, rh)) {
        // The particle's flux weight where it lands: the light's intensity toward it (falloffs in) times the
        // distance squared that punctual_incident divides by, over the sampling density.
        Hit h = surface(rh);
        vec3 to_light;
        float dist;
        vec3 beta = punctual_incident(light, h.p, to_light, dist) * (type == LIGHT_DIRECTIONAL ? 1.0 : dist * dist) * scale;
        // All events so far delta: a connection now is a caustic path (L S+ D E).
        bool chain = true;
        for (uint vertex = 1u;; ++vertex) {
            vec3 wi = -dir;
            bool front = dot(h.ng, wi) > 0.0;
            bool solid;
            Surface s = material_surface(h, front, solid);
            vec3 ng, n;
            facing_normals(h, wi, ng, n);
            // Connect to the camera (path segments: `vertex` from the light, one to the eye). At the first vertex
            // the path tracer's next-event estimation has that path.
            uint pixel;
            float importance;
            vec3 wc = normalize(eye - h.p);
            if (vertex >= 2u && dot(ng, wc) > 0.0 && camera_project(h.p, pixel, importance)) {
                // f(wc, wi) cos(ns, wi): radiance toward the camera per unit of the particle's flux density.
                vec3 f = brdf_cos(s, n, wc, wi) * abs(dot(ng, wc)) / max(abs(dot(ng, wi)), 1e-7);
                if (any(greaterThan(f, vec3(0.0)))) {
                    vec3 o = h.p + ng * eps;
                    ++rays;
                    if (!trace_any(o, wc, distance(o, eye))) splat(pixel, beta * f * importance, chain);
                }
            }
            if (vertex + 2u > max_segments) break;

            BsdfSample bs = sample_bsdf(s, n, wi, solid, rng_next(rng), rng_next(rng), rng_next(rng));
            // A first event that is not a delta one: the path tracer's path.
            if (!bs.valid || (vertex == 1u && bs.pdf > 0.0)) break;
            beta *= bs.weight * shading_correction(n, ng, wi, bs.dir);
            chain = chain && bs.pdf == 0.0;
            if (!russian_roulette(vertex, rng, beta)) break;
            origin = h.p + (dot(bs.dir, ng) > 0.0 ? ng : -ng) * eps;
            dir = bs.dir;
            ++rays;
            if (!trace_closest(origin, dir, 1e30, rh)) break;
            h = surface(rh);
        }
    }
    atomicAdd(ray_count, uint64_t(rays));
}
