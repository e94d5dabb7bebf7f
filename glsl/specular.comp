#version 460
#extension GL_GOOGLE_include_directive : require
// Mirrors and glass seen by the camera (docs/ARCHITECTURE.md "Specular"): at a pixel whose surface has delta lobes
// (a smooth reflection, a transmission), the camera ray goes on through the impostors with the frame's photon
// tracer (the Szirmay-Kalos use of distance impostors) and is shaded where it lands on a surface without them:
// emission, direct light (shadow maps, emitter lights) and the LGV's indirect light. The first vertex follows both
// the reflection and the transmission, weighted as bsdf.glsl samples them; later delta vertices follow the stronger
// of the two, up to MAX_DELTA_VERTICES. Caustics and the non-delta lobes at the pixel itself are the other passes'.
// Output: the radiance those lobes add.
#define BVH_NODES_BINDING 5
#define BVH_TRIANGLES_BINDING 6
#define BVH_ALPHA_BINDING 31
#define TEXTURES_SRGB_BINDING 9
#define TEXTURES_LINEAR_BINDING 10
#include "scene.glsl"
#include "bsdf.glsl"
#include "bvh.glsl"
#include "textures.glsl"
#include "scene_hits.glsl"
#define IMPOSTOR_BINDING 12
#define IMPOSTOR_PYRAMID_BINDING 33
#include "impostors.glsl"
#include "tracers.glsl"
#include "lights.glsl"
#include "distance_map.glsl"
#include "emitter_lights.glsl"
layout(local_size_x = 8, local_size_y = 8) in;

layout(std430, binding = 7) readonly buffer LgvCells { vec4 lgv_cells[]; };
layout(std430, binding = 8) readonly buffer EmitterLights { EmitterLight emitter_lights[]; };
layout(std430, binding = 24) readonly buffer EmitterTriangles { EmitterTriangle emitter_triangles[]; };
layout(binding = 11, rgba32f) uniform writeonly image2D out_specular;
// The part of out_specular that emitters and the sky give after one delta event: paths of two segments, which the
// reference counts as direct light (the composite's `direct` layer; the rest is `indirect`).
layout(binding = 25, rgba32f) uniform writeonly image2D out_seen_emission;
layout(binding = 17) uniform sampler2DArray cube_maps;
layout(binding = 18) uniform sampler2DArray ortho_maps;
layout(binding = 19, rgba32f) uniform readonly image2D gb_position_depth;
layout(binding = 20, rgba32f) uniform readonly image2D gb_normal_roughness;
layout(binding = 21, rgba32f) uniform readonly image2D gb_base_metallic;
layout(binding = 22, rgba32f) uniform readonly image2D gb_emission_material;

#include "direct_light.glsl"
#include "lgv_lookup.glsl"

#define REFINED_LIST_BINDING 23
#include "refined_pixels.glsl"

layout(push_constant) uniform Push {
    LgvGrid grid;
    vec4 eye_eps;        // xyz: camera; w: ray offset off surfaces
    uvec4 emitters;      // direct_light's `emitters` (src/scene/gpu.rs emitter_sampling)
    uint light_count;
    uint lgv_mode;  // LGV_* (lgv_modes.glsl), 0: no LGV
    float scene_radius;
    uint sample_index;   // this sub-pixel sample (from the second on, only the pixels composite.comp refines)
    uint shadow_rays;    // 1: punctual lights' shadows from BVH rays, 0: from their distance maps
    uint batches;        // direct_light's `batches` (src/passes/mod.rs SubPixelSample)
} pc;

const uint MAX_DELTA_VERTICES = 6u;

// The delta lobes of s seen from v (n facing v): the reflection's and the transmission's weights.
void delta_lobes(Surface s, vec3 n, vec3 v, out vec3 reflect_weight, out vec3 transmit_weight) {
    float nv = max(dot(n, v), 1e-6);
    LobeProbabilities p = lobe_probabilities(s, nv);
    transmit_weight = p.transmit * s.base;
    reflect_weight = is_smooth(s) ? specular_reflectance(s, nv) : vec3(0.0);
}

bool has_delta(vec3 reflect_weight, vec3 transmit_weight) {
    return max(max(reflect_weight.r, reflect_weight.g), reflect_weight.b) > 0.0
        || max(max(transmit_weight.r, transmit_weight.g), transmit_weight.b) > 0.0;
}

// The direction a delta lobe leaves in: the mirror direction, or through the surface (refracted when solid,
// straight through a thin wall); total internal reflection mirrors.
vec3 delta_direction(bool transmit, Surface s, vec3 n, vec3 v, bool solid) {
    if (!transmit) return reflect(-v, n);
    if (!solid) return -v;
    vec3 t = refract(-v, n, 1.0 / s.ior);
    return dot(t, t) == 0.0 ? reflect(-v, n) : normalize(t);
}

// Radiance arriving at o along unit d, after at most MAX_DELTA_VERTICES delta vertices on the stronger lobe;
// `noise` gains the luminance of its shadow rays' noise (direct_light's); `seen`: the part of it that emission or
// the sky gives where the ray from o lands (no delta vertex on the way).
vec3 radiance_along(vec3 o, vec3 d, inout Rng rng, inout float noise, out vec3 seen) {
    vec3 throughput = vec3(1.0);
    seen = vec3(0.0);
    for (uint k = 0u; k < MAX_DELTA_VERTICES; ++k) {
        RayHit rh;
        if (!trace_path_segment(o, d, pc.eye_eps.w, true, vec3(0.0), rh)) {
            vec3 sky = throughput * env_radiance_smooth(d);
            if (k == 0u) seen = sky;
            return sky;
        }
        Hit h = surface(rh);
        vec3 v = -d;
        bool front = dot(h.ng, v) > 0.0;
        vec3 ng, n;
        facing_normals(h, v, ng, n);
        bool solid;
        Surface s = material_surface(h, front, solid);
        vec3 reflect_weight, transmit_weight;
        delta_lobes(s, n, v, reflect_weight, transmit_weight);
        if (luminance(reflect_weight + transmit_weight) <= luminance(gathered_albedo(s, max(dot(n, v), 0.0)))) {
            // Mostly not delta (the delta lobes reflect less than the others): shade here. Against the others,
            // not a fixed share: a tinted glass or a darker mirror-smooth metal is delta whatever its colour.
            vec3 shaded = front ? emission_at(rh.triangle, rh.u, rh.v) : vec3(0.0);
            if (k == 0u) seen = throughput * shaded;
            float shaded_noise;
            shaded += direct_light(s, h.p, n, v, pc.light_count, pc.emitters, pc.eye_eps.w, pc.shadow_rays != 0u,
                                   pc.batches, rng, shaded_noise);
            noise += luminance(throughput) * shaded_noise;
            if (pc.lgv_mode != 0u) shaded += lgv_indirect(pc.grid, pc.lgv_mode, s, h.p, n, v);
            return throughput * shaded;
        }
        bool transmit = dot(transmit_weight, vec3(1.0)) > dot(reflect_weight, vec3(1.0));
        throughput *= transmit ? transmit_weight : reflect_weight;
        d = delta_direction(transmit, s, n, v, solid);
        o = h.p + (dot(d, ng) > 0.0 ? ng : -ng) * pc.eye_eps.w;
    }
    return vec3(0.0);
}

void main() {
    ivec2 pixel;
    if (!screen_pixel(pc.sample_index, imageSize(out_specular), pixel)) return;
    trace_scene_radius = pc.scene_radius;
    vec4 pd = imageLoad(gb_position_depth, pixel);
    vec3 radiance = vec3(0.0), seen_emission = vec3(0.0);
    float noise = 0.0;
    Rng rng = rng_seed(uint(pixel.x), uint(pixel.y), pc.sample_index);
    if (pd.w > 0.0) {
        vec4 nr = imageLoad(gb_normal_roughness, pixel);
        vec4 bm = imageLoad(gb_base_metallic, pixel);
        Material m = materials[uint(imageLoad(gb_emission_material, pixel).w + 0.5)];
        vec3 v = normalize(pc.eye_eps.xyz - pd.xyz);
        vec3 n = nr.xyz;
        // The G-buffer sees front and back faces alike; a solid body is entered from outside.
        bool solid = m.specular_color.a > 0.5;
        Surface s = Surface(bm.rgb, bm.a, nr.w, m.params.z, m.params.w, m.specular_color.rgb, m.emission_transmission.a);
        vec3 reflect_weight, transmit_weight;
        delta_lobes(s, n, v, reflect_weight, transmit_weight);
        if (has_delta(reflect_weight, transmit_weight)) {
            for (int lobe = 0; lobe < 2; ++lobe) {
                vec3 w = lobe == 0 ? reflect_weight : transmit_weight;
                if (max(max(w.r, w.g), w.b) <= 0.0) continue;
                vec3 d = delta_direction(lobe == 1, s, n, v, solid);
                vec3 o = pd.xyz + (dot(d, n) > 0.0 ? n : -n) * pc.eye_eps.w;
                float along_noise = 0.0;
                vec3 seen;
                radiance += w * radiance_along(o, d, rng, along_noise, seen);
                seen_emission += w * seen;
                noise += luminance(w) * along_noise;
            }
        }
    }
    // w: the luminance of the shadow rays' noise in it (composite.comp).
    imageStore(out_specular, pixel, vec4(radiance, noise));
    imageStore(out_seen_emission, pixel, vec4(seen_emission, 0.0));
}
