#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
// Ground truth: a unidirectional path tracer over the BVH with the same materials, lights and units as the
// estimators. Next-event estimation for punctual lights (every light, shadow rays), for emissive
// triangles (one, chosen by power, MIS with BSDF sampling, power heuristic) and for the environment (one direction
// by its texels' weights, MIS the same way; where the camera or delta lobes alone see it, its bilinear radiance,
// as Mitsuba's envmap shows it, elsewhere the piecewise-constant radiance it is sampled by); Russian roulette after
// RR_START bounces. Each invocation owns one pixel and adds one jittered sample (box filter) to its sums: a
// dispatch is one sample per pixel, so that no invocation runs long (lavapipe loses the results of
// invocations that trace thousands of rays).
// Path length counts segments camera-to-light like Mitsuba's max_depth: emission seen directly is 1,
// one-bounce direct light is 2. The `direct` sum holds paths of at most 2 segments.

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
#include "environment.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

struct Accum { vec4 radiance; vec4 direct; vec4 albedo; vec4 normal_depth; vec4 caustics; };

// Layers 0-4: Accum's members in order (an image: a storage buffer binding is too small for large frames).
layout(binding = 7, rgba32f) uniform image2DArray sums;
// Rays traced (closest-hit and shadow), for rays/s.
layout(std430, binding = 8) buffer RayCount { uint64_t ray_count; };

// Probability density (solid angle, from p) of choosing the emitter point q on `triangle` by light sampling.
float emitter_pdf(uint triangle, vec3 p, vec3 q, vec3 ng_e) {
    uint i0 = indices[3u * triangle], i1 = indices[3u * triangle + 1u], i2 = indices[3u * triangle + 2u];
    vec3 p0 = vertex_position(i0), p1 = vertex_position(i1), p2 = vertex_position(i2);
    float area = 0.5 * length(cross(p1 - p0, p2 - p0));
    float select = area * luminance(triangle_emission(triangle)) / pc.emitter_total;
    vec3 d = q - p;
    float cos_e = abs(dot(ng_e, normalize(d)));
    return select / area * dot(d, d) / max(cos_e, 1e-7);
}

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    uint width = pc.size_sample.x, height = pc.size_sample.y;
    if (pixel.x >= width || pixel.y >= height) return;
    vec3 eye = pc.eye_epsilon.xyz;
    float eps = pc.eye_epsilon.w;
    vec3 forward = pc.forward_tan.xyz;
    uint max_segments = pc.counts.z;
    ivec2 at = ivec2(pixel);
    Accum acc = Accum(imageLoad(sums, ivec3(at, 0)), imageLoad(sums, ivec3(at, 1)), imageLoad(sums, ivec3(at, 2)),
                      imageLoad(sums, ivec3(at, 3)), imageLoad(sums, ivec3(at, 4)));
    uint rays = 0u;

    {
        Rng rng = rng_seed(pixel.y * width + pixel.x, pc.size_sample.z, pc.counts.w);
        vec3 dir = camera_ray((vec2(pixel) + vec2(rng_next(rng), rng_next(rng))) / vec2(width, height));
        vec3 origin = eye;
        vec3 throughput = vec3(1.0), radiance = vec3(0.0), direct = vec3(0.0), caustics = vec3(0.0);
        // The path so far is a caustic one, camera side first: a non-delta event at the first vertex, delta events
        // since (E D S+ ... once an emitter is hit after at least one of them).
        bool caustic_chain = false;
        float prev_pdf = 0.0;  // density of the last BSDF sample (0: delta or camera)
        // Whether next-event estimation at the last vertex could have drawn this direction: it takes none below
        // the geometric normal's horizon, which BSDF sampling about the shading normal can; light found along
        // those takes MIS weight 1 (weighed against a light density NEE never realises, it was lost).
        bool prev_nee = false;
        vec3 prev_p = eye;
        for (uint vertex = 0u; vertex + 1u <= max_segments; ++vertex) {
            RayHit rh;
            ++rays;
            if (!trace_closest(origin, dir, 1e30, rh)) {
                // Into the environment, weighed against sampling it at the previous vertex.
                vec3 le = vec3(0.0);
                if (prev_pdf > 0.0) {
                    float pl = prev_nee ? env_pdf(dir) : 0.0;
                    le = env_radiance(dir) * (prev_pdf * prev_pdf / (prev_pdf * prev_pdf + pl * pl));
                } else if (vertex > 0u || env_background()) {
                    le = env_radiance_smooth(dir);
                }
                vec3 c = throughput * le;
                radiance += c;
                if (vertex <= 1u) direct += c;
                if (vertex >= 2u && caustic_chain) caustics += c;
                break;
            }
            Hit h = surface(rh);
            vec3 v = -dir;
            bool front = dot(h.ng, v) > 0.0;
            // Emission (front face only), weighed against emitter sampling at the previous vertex.
            vec3 le = front ? emission_at(rh.triangle, rh.u, rh.v) : vec3(0.0);
            if (any(greaterThan(le, vec3(0.0)))) {
                float w = 1.0;
                if (prev_pdf > 0.0 && pc.counts.y > 0u && prev_nee) {
                    float pl = emitter_pdf(rh.triangle, prev_p, h.p, h.ng);
                    w = prev_pdf * prev_pdf / (prev_pdf * prev_pdf + pl * pl);
                }
                vec3 c = throughput * le * w;
                radiance += c;
                if (vertex <= 1u) direct += c;
                if (vertex >= 2u && caustic_chain) caustics += c;
            }
            bool solid;
            Surface s = material_surface(h, front, solid);
            if (vertex == 0u) {
                acc.albedo.rgb += s.base;
                acc.normal_depth += vec4(front ? h.ns : -h.ns, dot(h.p - eye, forward));
            }
            if (vertex + 2u > max_segments) break;

            vec3 ng, n;
            facing_normals(h, v, ng, n);
            vec3 lit_origin = h.p + ng * eps;

            // Next-event estimation: every punctual light.
            for (uint i = 0u; i < pc.counts.x; ++i) {
                vec3 l;
                float dist;
                vec3 e = punctual_incident(lights[i], h.p, l, dist);
                vec3 f = brdf_cos(s, n, v, l);
                if (dot(ng, l) <= 0.0 || all(equal(e * f, vec3(0.0)))) continue;
                ++rays;
                // Shadow rays start at the offset origin: measure the distance to the light from there.
                float reach = light_type(lights[i]) == LIGHT_DIRECTIONAL ? dist : distance(lights[i].position_type.xyz, lit_origin);
                if (trace_any(lit_origin, l, reach)) continue;
                vec3 c = throughput * e * f;
                radiance += c;
                if (vertex == 0u) direct += c;
            }
            // Next-event estimation: one point on one emissive triangle, by power.
            if (pc.counts.y > 0u) {
                Emitter em = emitters[pick_emitter(rng_next(rng), pc.counts.y)];
                uint i0 = indices[3u * em.triangle], i1 = indices[3u * em.triangle + 1u], i2 = indices[3u * em.triangle + 2u];
                vec3 p0 = vertex_position(i0), p1 = vertex_position(i1), p2 = vertex_position(i2);
                float su = sqrt(rng_next(rng)), sv = rng_next(rng);
                vec3 q = (1.0 - su) * p0 + su * (1.0 - sv) * p1 + su * sv * p2;
                vec3 ng_e = normalize(cross(p1 - p0, p2 - p0));
                // From the offset origin, so that the shadow ray ends just short of q at any angle.
                vec3 d = q - lit_origin;
                float dist = length(d);
                vec3 l = d / max(dist, 1e-20);
                vec3 f = brdf_cos(s, n, v, l);
                bool unoccluded = false;
                // A MASK or BLEND emitter emits where it is there (its coin for BLEND, as a ray that meets it).
                if (dot(ng_e, -l) > 0.0 && dot(ng, l) > 0.0 && any(greaterThan(f, vec3(0.0)))
                    && triangle_covers(em.triangle, su * (1.0 - sv), su * sv, lit_origin, l)) {
                    ++rays;
                    unoccluded = !trace_any(lit_origin, l, dist - eps);
                }
                if (unoccluded) {
                    float pl = emitter_pdf(em.triangle, h.p, q, ng_e);
                    float pb = bsdf_pdf(s, n, v, l);
                    vec3 c = throughput * f * emission_at(em.triangle, su * (1.0 - sv), su * sv)
                             * (pl / (pl * pl + pb * pb));
                    radiance += c;
                    if (vertex == 0u) direct += c;
                }
            }

            // Next-event estimation: one direction of the environment.
            if (env_present()) {
                float pl;
                vec3 l = env_sample(rng_next(rng), rng_next(rng), rng_next(rng), pl);
                vec3 f = brdf_cos(s, n, v, l);
                if (pl > 0.0 && dot(ng, l) > 0.0 && any(greaterThan(f, vec3(0.0)))) {
                    ++rays;
                    if (!trace_any(lit_origin, l, 1e30)) {
                        float pb = bsdf_pdf(s, n, v, l);
                        vec3 c = throughput * f * env_radiance(l) * (pl / (pl * pl + pb * pb));
                        radiance += c;
                        if (vertex == 0u) direct += c;
                    }
                }
            }

            // Continue the path.
            BsdfSample bs = sample_bsdf(s, n, v, solid, rng_next(rng), rng_next(rng), rng_next(rng));
            if (!bs.valid) break;
            throughput *= bs.weight;
            caustic_chain = vertex == 0u ? bs.pdf > 0.0 : caustic_chain && bs.pdf == 0.0;
            prev_pdf = bs.pdf;
            prev_nee = dot(ng, bs.dir) > 0.0;
            prev_p = h.p;
            // Offset to the side the new ray leaves on (through the surface for transmission).
            origin = h.p + (dot(bs.dir, ng) > 0.0 ? ng : -ng) * eps;
            dir = bs.dir;
            if (!russian_roulette(vertex, rng, throughput)) break;
        }
        acc.radiance.rgb += radiance;
        acc.direct.rgb += direct;
        acc.caustics.rgb += caustics;
    }
    imageStore(sums, ivec3(at, 0), acc.radiance);
    imageStore(sums, ivec3(at, 1), acc.direct);
    imageStore(sums, ivec3(at, 2), acc.albedo);
    imageStore(sums, ivec3(at, 3), acc.normal_depth);
    imageStore(sums, ivec3(at, 4), acc.caustics);
    atomicAdd(ray_count, uint64_t(rays));
}
