#version 460
#extension GL_GOOGLE_include_directive : require
// Photon emission and tracing (docs/ARCHITECTURE.md "Photons"): one invocation per photon, deterministic from
// (photon index, seed). A photon belongs to one source (a punctual light, or all emissive triangles as one), whose
// photon range the CPU sized by power; its start comes from a rotated Kronecker sequence (Roberts' R2 for punctual
// lights, R5 for emissive triangles) over its index within the source. It is then traced by the tracer of
// tracers.glsl for up to max_bounces hits, recording each hit before the material scatters it (sample_bsdf) or
// Russian roulette ends it. With an impostor tracer, the first segment of a point, spot or directional light's
// photon is a lookup in the light's own map instead.
// Photons carry importance the other way round from camera paths; with the symmetric BSDF of bsdf.glsl and no
// shading-normal correction, the same sampling serves both.

#define BVH_NODES_BINDING 5
#define BVH_TRIANGLES_BINDING 6
#define BVH_ALPHA_BINDING 31
#define TEXTURES_SRGB_BINDING 9
#define TEXTURES_LINEAR_BINDING 10
#include "scene.glsl"
#include "bsdf.glsl"
#include "random.glsl"
#include "bvh.glsl"
#include "textures.glsl"
#include "scene_hits.glsl"
#define IMPOSTOR_BINDING 12
#define IMPOSTOR_PYRAMID_BINDING 33
#include "impostors.glsl"
#include "tracers.glsl"
#include "photon_records.glsl"
#include "lights.glsl"
#include "environment.glsl"

layout(local_size_x = 64) in;

// Photons first .. first + count come from light `light` (SOURCE_EMISSIVE: the emissive triangles,
// SOURCE_ENVIRONMENT: the environment map).
struct Source { uint first; uint count; uint light; uint pad; };

const uint SOURCE_EMISSIVE = 0xffffffffu;
const uint SOURCE_ENVIRONMENT = 0xfffffffeu;

layout(std430, binding = 7) readonly buffer Sources { Source sources[]; };
layout(std430, binding = 8) writeonly buffer Records { PhotonRecord records[]; };
layout(std430, binding = 11) writeonly buffer Emitted { PhotonEmitted emitted[]; };

layout(push_constant) uniform Push {
    vec4 centre_footprint;  // scene centre; w: radius of the disc directional photons start on (scene radius)
    float epsilon;          // ray offset against self-intersection (scene-scaled)
    float emitter_total;    // sum over emitters of area x luminance(emission factor)
    uint batch_end;         // the photon after this batch's last: the dispatch's last group runs past it
    uint first_photon;      // of this dispatch
    uint max_bounces;
    uint seed;
    uint source_count;
    uint emitter_count;
    uint batch_first;       // photon of the batch's first record and emitted slot
} pc;

// Kronecker steps of Roberts' R_d sequences (1 / phi_d^k, phi_d^(d+1) = phi_d + 1) in 32-bit fixed point: the
// wrapping integer sum is exact for any photon index, where a float fract(j * alpha) would lose bits. R2 is
// the better choice in 2D (punctual lights), R5 covers the 5 dimensions of an emissive-triangle photon.
const uint R2[2] = uint[2](0xc13fa9a9u, 0x91e10da5u);
const uint R5[5] = uint[5](0xe19b01aau, 0xc6d1d6c8u, 0xaf36d01eu, 0x9a69443fu, 0x881403b9u);

// Dimension `dim` of sample j of the sequence with that dimension's `step`, rotated (Cranley-Patterson) by
// the seed; uniform in [0, 1).
float kronecker(uint j, uint dim, uint step) {
    uint x = pcg_hash(dim ^ pcg_hash(pc.seed)) + j * step;
    return float(x >> 8u) * (1.0 / 16777216.0);
}

// The source whose range holds photon p (ranges are sorted and cover every photon).
Source source_of(uint p) {
    uint lo = 0u, hi = pc.source_count - 1u;
    while (lo < hi) {
        uint mid = (lo + hi + 1u) / 2u;
        if (sources[mid].first <= p) lo = mid; else hi = mid - 1u;
    }
    return sources[lo];
}

// Photon j of source src: its origin, direction and flux. Flux = (emitted radiant intensity or radiance) / (the
// density it was sampled with) / count, so the flux of a source's photons adds up to its power in expectation.
void emit(Source src, uint j, out vec3 origin, out vec3 dir, out vec3 flux) {
    float n = float(src.count);
    if (src.light == SOURCE_EMISSIVE) {
        // Triangle by power (area x luminance), uniform point, cosine-weighted about the front face.
        uint t = emitters[pick_emitter(kronecker(j, 0u, R5[0]), pc.emitter_count)].triangle;
        uint i0 = indices[3u * t], i1 = indices[3u * t + 1u], i2 = indices[3u * t + 2u];
        vec3 p0 = vertex_position(i0), p1 = vertex_position(i1), p2 = vertex_position(i2);
        float su = sqrt(kronecker(j, 1u, R5[1])), sv = kronecker(j, 2u, R5[2]);
        float b1 = su * (1.0 - sv), b2 = su * sv;
        vec3 ng = normalize(cross(p1 - p0, p2 - p0));
        vec3 radiance = emission_at(t, b1, b2);
        origin = (1.0 - b1 - b2) * p0 + b1 * p1 + b2 * p2 + ng * pc.epsilon;
        dir = sample_cosine(ng, kronecker(j, 3u, R5[3]), kronecker(j, 4u, R5[4]));
        // L cos / (choice / area x cos / pi) = pi L area / choice = pi L total / luminance(triangle_emission).
        flux = radiance * PI * pc.emitter_total / (luminance(triangle_emission(t)) * n);
        // A MASK or BLEND emitter emits where it is there (its coin for BLEND): elsewhere the photon carries none.
        if (impostor_header.y != 0u) {
            if (!triangle_covers(t, b1, b2, origin, dir)) flux = vec3(0.0);
        }
        return;
    }
    if (src.light == SOURCE_ENVIRONMENT) {
        // A direction by the map's weights, then uniform on the disc that covers the scene across it, one
        // footprint radius out that way: L / (pdf x 1 / disc area) / count.
        float pdf;
        vec3 towards = env_sample(kronecker(j, 0u, R5[0]), kronecker(j, 1u, R5[1]), kronecker(j, 2u, R5[2]), pdf);
        vec3 t, b;
        basis(towards, t, b);
        float radius = pc.centre_footprint.w;
        float r = radius * sqrt(kronecker(j, 3u, R5[3])), phi = 2.0 * PI * kronecker(j, 4u, R5[4]);
        origin = pc.centre_footprint.xyz + towards * radius + r * (cos(phi) * t + sin(phi) * b);
        dir = -towards;
        flux = pdf > 0.0 ? env_radiance(towards) * PI * radius * radius / (pdf * n) : vec3(0.0);
        return;
    }
    float u1 = kronecker(j, 0u, R2[0]), u2 = kronecker(j, 1u, R2[1]);
    Light l = lights[src.light];
    uint type = light_type(l);
    vec3 axis = l.direction_range.xyz, t, b;
    basis(axis, t, b);
    float phi = 2.0 * PI * u2;
    if (type == LIGHT_DIRECTIONAL) {
        // Uniform on the disc that covers the scene, one footprint radius upstream of its centre (outside it).
        float radius = pc.centre_footprint.w;
        float r = radius * sqrt(u1);
        origin = pc.centre_footprint.xyz - axis * radius + r * (cos(phi) * t + sin(phi) * b);
        dir = axis;
        flux = l.intensity_map.rgb * PI * radius * radius / n;
        return;
    }
    origin = l.position_type.xyz;
    if (type == LIGHT_POINT) {
        float z = 1.0 - 2.0 * u1, s = sqrt(max(0.0, 1.0 - z * z));
        dir = vec3(s * cos(phi), s * sin(phi), z);
        flux = l.intensity_map.rgb * 4.0 * PI / n;
        return;
    }
    // Spot: uniform in the outer cone, the smooth falloff folded into the flux. The range window is a falloff
    // with distance, not of emitted power: the flux takes it at the first hit (main).
    float cos_outer = l.cone_ortho.x;
    float c = 1.0 - u1 * (1.0 - cos_outer), s = sqrt(max(0.0, 1.0 - c * c));
    dir = normalize(s * cos(phi) * t + s * sin(phi) * b + c * axis);
    float ramp = clamp((c - cos_outer) * l.cone_ortho.y, 0.0, 1.0);
    flux = l.intensity_map.rgb * ramp * ramp * 2.0 * PI * (1.0 - cos_outer) / n;
}

// Whether a punctual light's own map decides the first segment of a photon from light src (for the impostor
// tracers), and `found` a hit there. Texels at a silhouette may name a triangle the ray just misses (a crossing
// beside it is accepted only where the 2x2 texels hold one surface), and an emitter has no centre for a map of its
// own: the scene's cubes are not placed for the segments it leaves undecided (trace_path_segment's `blind`: the BVH
// fallback takes them).
bool first_segment_decided(Source src, vec3 origin, vec3 dir, out RayHit rh, out bool found) {
    found = false;
    if (TRACER == TRACER_EXACT || src.light == SOURCE_EMISSIVE || src.light == SOURCE_ENVIRONMENT) return false;
    Light l = lights[src.light];
    uint map = uint(l.intensity_map.w + 0.5);
    bool empty;
    // With the fallback, a lookup at a depth step (an edge the texels do not resolve) goes to the BVH.
    bool exact_edges = BVH_FALLBACK != 0u;
    found = light_type(l) == LIGHT_DIRECTIONAL
        ? impostor_lookup_ortho(map, dir, l.cone_ortho.xyz, l.cone_ortho.w, origin, pc.epsilon, exact_edges, rh, empty)
        : impostor_lookup_from_centre(map, origin, dir, pc.epsilon, exact_edges, rh, empty);
    // A cut-out where it is not there is no hit: the segment is traced as any other (trace_path_segment).
    if (impostor_header.y != 0u) {
        if (found && !triangle_covers(rh.triangle, rh.u, rh.v, origin, dir)) return false;
    }
    // The light's map sees nothing around the photon's direction: it leaves the scene.
    return found || empty;
}

void main() {
    uint photon = pc.first_photon + gl_GlobalInvocationID.x;
    if (photon >= pc.batch_end) return;
    trace_scene_radius = pc.centre_footprint.w;
    Source src = source_of(photon);
    vec3 origin, dir, flux;
    emit(src, photon - src.first, origin, dir, flux);
    vec3 emitted_flux = flux;
    Rng rng = rng_seed(photon, pc.seed, 0u);
    uint base = (photon - pc.batch_first) * pc.max_bounces;
    uint hits = 0u, segments = 0u;
    vec3 escape_origin = vec3(0.0), escape_dir = vec3(0.0);
    bool specular_only = true, after_delta = false;
    // The surface the next segment leaves (none from a light).
    vec3 origin_normal = vec3(0.0);
    while (hits < pc.max_bounces) {
        RayHit rh;
        ++segments;
        // One call of the tracers (each is inlined where it is called).
        bool found;
        if (!(hits == 0u && first_segment_decided(src, origin, dir, rh, found))) {
            found = trace_path_segment(origin, dir, pc.epsilon, hits == 0u || after_delta, origin_normal, rh);
        }
        if (!found) {
            escape_origin = origin;
            escape_dir = dir;
            break;
        }
        Hit h = surface(rh);
        // A point or spot light's range window at the first hit, where direct light and the reference take it
        // (lights.glsl punctual_incident): without it a ranged light's indirect light was as if it had none.
        if (hits == 0u && src.light != SOURCE_EMISSIVE && src.light != SOURCE_ENVIRONMENT
            && light_type(lights[src.light]) != LIGHT_DIRECTIONAL) {
            flux *= range_window(lights[src.light], rh.t);
        }
        vec3 v = -dir;
        bool front = dot(h.ng, v) > 0.0;
        vec3 ng, n;
        facing_normals(h, v, ng, n);
        uint flags = min(hits, PHOTON_BOUNCES_MASK) | (specular_only ? PHOTON_SPECULAR_ONLY : 0u);
        bool solid;
        Surface s = material_surface(h, front, solid);
        // What the LGV re-emits from here as Lambertian (a mirror's reflection is the photon's next segment only).
        vec3 gathered = gathered_albedo(s, max(dot(n, v), 0.0));
        // Recorded with the normal before the normal map: the gatherers bin arrivals by orientation against
        // cell areas binned by the vertex normals (src/passes/lgv_density.rs), and a map's tilts would move
        // a floor's light into the bins of the walls beside it.
        vec3 n_record = facing_shading(h, h.nv, v);
        records[base + hits] = PhotonRecord(h.p, flags, n_record, h.material, dir, rh.t, flux, pack_albedo(gathered));
        ++hits;
        if (hits == pc.max_bounces) break;

        BsdfSample bs = sample_bsdf(s, n, v, solid, rng_next(rng), rng_next(rng), rng_next(rng));
        if (!bs.valid) break;
        // Russian roulette by the sample's albedo estimate: survivors keep about the flux they had.
        float survive = min(1.0, max(bs.weight.r, max(bs.weight.g, bs.weight.b)));
        if (!(rng_next(rng) < survive)) break;
        flux *= bs.weight / survive;
        after_delta = bs.pdf == 0.0;
        specular_only = specular_only && after_delta;
        // Offset to the side the new ray leaves on (through the surface for transmission).
        origin = h.p + (dot(bs.dir, ng) > 0.0 ? ng : -ng) * pc.epsilon;
        origin_normal = ng;
        dir = bs.dir;
    }
    emitted[photon - pc.batch_first] = PhotonEmitted(emitted_flux, hits, escape_origin, segments | (fallback_segments << 16),
                                                      escape_dir, impostor_fetches);
    for (uint k = hits; k < pc.max_bounces; ++k) {
        records[base + k] = PhotonRecord(vec3(0.0), PHOTON_UNUSED, vec3(0.0), 0u, vec3(0.0), 0.0, vec3(0.0), 0u);
    }
}
