#version 460
#extension GL_GOOGLE_include_directive : require
// Composite: the final radiance and the AOVs, a layer each of `aovs` for one readback copy. The first sub-pixel sample,
// at the pixel's centre, stands for the pixel where it finds no edge (needs_samples); elsewhere every sample adds
// its share (a box filter over the pixel).
// radiance = emission + direct + indirect + caustics; indirect and caustics are the diffuse albedo / pi times an
// irradiance: for indirect, the LGV's at the pixel's surface (lgv_lookup.glsl: the density LGV's, or the
// propagated one's) or a screen-space one (the splatting baseline); for caustics a screen-space one; mirrors
// and glass add what the camera sees through them (specular.comp).
#include "scene.glsl"
#include "brdf.glsl"
#include "lgv.glsl"
#include "sh.glsl"
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0, rgba32f) uniform readonly image2D gb_position_depth;
layout(binding = 1, rgba32f) uniform readonly image2D gb_normal_roughness;
layout(binding = 2, rgba32f) uniform readonly image2D gb_base_metallic;
layout(binding = 3, rgba32f) uniform readonly image2D direct;

struct Pixel {
    vec4 radiance;
    vec4 direct;
    vec4 indirect;
    vec4 caustics;
    vec4 albedo;
    vec4 normal_depth;
};
// Layers 0-5: Pixel's members in order (src/passes/composite.rs AOV_LAYERS).
layout(binding = 4, rgba32f) uniform image2DArray aovs;

Pixel load_pixel(ivec2 p) {
    return Pixel(imageLoad(aovs, ivec3(p, 0)), imageLoad(aovs, ivec3(p, 1)), imageLoad(aovs, ivec3(p, 2)),
                 imageLoad(aovs, ivec3(p, 3)), imageLoad(aovs, ivec3(p, 4)), imageLoad(aovs, ivec3(p, 5)));
}

void store_pixel(ivec2 p, Pixel o) {
    imageStore(aovs, ivec3(p, 0), o.radiance);
    imageStore(aovs, ivec3(p, 1), o.direct);
    imageStore(aovs, ivec3(p, 2), o.indirect);
    imageStore(aovs, ivec3(p, 3), o.caustics);
    imageStore(aovs, ivec3(p, 4), o.albedo);
    imageStore(aovs, ivec3(p, 5), o.normal_depth);
}
layout(std430, binding = 5) readonly buffer LgvCells { vec4 lgv_cells[]; };
layout(std430, binding = 6) readonly buffer Materials { Material materials[]; };
layout(binding = 7, rgba32f) uniform readonly image2D gb_emission_material;
layout(binding = 8, rgba32f) uniform readonly image2D indirect_irradiance;
layout(binding = 9, rgba32f) uniform readonly image2D caustic_irradiance;
// What mirrors and glass at the pixel add (specular.comp), and the part of it that emitters and the sky give after
// one delta event (the `direct` layer's, as the reference's paths of two segments; the rest is `indirect`).
layout(binding = 10, rgba32f) uniform readonly image2D specular_radiance;
layout(binding = 13, rgba32f) uniform readonly image2D specular_seen_emission;
// The pixels that take the frame's later sub-pixel samples, written with the first: depth 1.0's bits for each
// (the later samples' G-buffer starts from it as its depth buffer), 0 elsewhere; and their list.
layout(std430, binding = 11) writeonly buffer RefinedPixels { uint refined[]; };
#define REFINED_LIST_BINDING 12
#include "refined_pixels.glsl"

// Sources of indirect light (bits of Push.sources).
const uint FROM_LGV = 1u;
const uint FROM_INDIRECT_IMAGE = 2u;
const uint FROM_CAUSTIC_IMAGE = 4u;
const uint FROM_SPECULAR_IMAGE = 8u;

layout(push_constant) uniform Push {
    LgvGrid grid;
    vec4 eye;
    uint sources;
    uint lgv_mode;  // LGV_* (lgv_modes.glsl) when FROM_LGV
    uint sample_index;  // this sub-pixel sample, of
    uint samples;       // the frame's (box filter: each weighs 1 / samples where a pixel takes them all)
    uint refine_all;    // 1: every pixel takes every sample (the scene has BLEND materials: stochastic coverage)
} pc;

// A pixel takes the later sub-pixel samples where its first sample and its 4 neighbours' are not one smooth
// surface: a silhouette or crease (another material, a normal turned by more than REFINE_NORMAL_COS, a neighbour
// off the tangent plane by REFINE_PLANE of the view depth), or what direct light and mirrors show not linear across
// it (shadow and beam edges, highlights, texture detail): the second difference along a row or column more than
// REFINE_CONTRAST of the pixel's radiance plus REFINE_NOISE standard deviations of the shadow rays' noise in it.
// Elsewhere the first sample stands for the whole pixel: the box filter of a linear neighbourhood is its value, so
// light that only falls off (near an emitter) takes no more samples, nor does a penumbra wider than a pixel, whose
// first sample traced the shadow rays of all the samples (direct_light.glsl).
const float REFINE_CONTRAST = 0.05;
const float REFINE_NOISE = 3.0;
const float REFINE_NORMAL_COS = 0.95;
const float REFINE_PLANE = 0.01;

// The luminance of the direct light and what mirrors show at q, and of its shadow rays' noise (direct.comp,
// specular.comp).
vec2 shown(ivec2 q) {
    vec4 d = imageLoad(direct, q);
    if ((pc.sources & FROM_SPECULAR_IMAGE) != 0u) d += imageLoad(specular_radiance, q);
    return vec2(luminance(d.rgb), d.w);
}

// `pd`, `n`, `material`: the pixel's G-buffer; `radiance`: its first sample's luminance, all light included.
bool needs_samples(ivec2 pixel, ivec2 size, vec4 pd, vec3 n, float material, float radiance) {
    vec2 here = shown(pixel);
    // A change of less than this is not worth the samples.
    float least = REFINE_CONTRAST * max(radiance, here.x);
    // Each axis: its two neighbours (one at the image's border): their luminance summed, how many, and the
    // variance of their noise.
    vec2 sum = vec2(0.0), count = vec2(0.0), variance = vec2(0.0);
    const ivec2 neighbours[4] = ivec2[4](ivec2(-1, 0), ivec2(1, 0), ivec2(0, -1), ivec2(0, 1));
    for (int k = 0; k < 4; ++k) {
        ivec2 q = clamp(pixel + neighbours[k], ivec2(0), size - 1);
        if (q == pixel) continue;
        vec4 qd = imageLoad(gb_position_depth, q);
        if ((qd.w > 0.0) != (pd.w > 0.0)) return true;
        vec2 there = shown(q);
        sum[k / 2] += there.x;
        count[k / 2] += 1.0;
        variance[k / 2] += there.y * there.y;
        if (pd.w <= 0.0) continue;
        if (imageLoad(gb_emission_material, q).w != material) return true;
        if (dot(imageLoad(gb_normal_roughness, q).xyz, n) < REFINE_NORMAL_COS) return true;
        if (abs(dot(qd.xyz - pd.xyz, n)) > REFINE_PLANE * pd.w) return true;
    }
    // The second difference (a step or a peak between the neighbours; zero on a slope), or at the border the
    // first, beyond what the noise explains.
    for (int axis = 0; axis < 2; ++axis) {
        if (count[axis] == 0.0) continue;
        float noise = sqrt(variance[axis] + count[axis] * count[axis] * here.y * here.y);
        if (abs(sum[axis] - count[axis] * here.x) > least + REFINE_NOISE * noise) return true;
    }
    return false;
}

#include "lgv_lookup.glsl"

void main() {
    ivec2 size = imageSize(direct);
    ivec2 pixel;
    if (!screen_pixel(pc.sample_index, size, pixel)) return;
    uint i = pixel.y * size.x + pixel.x;
    vec4 pd = imageLoad(gb_position_depth, pixel);
    bool hit = pd.w > 0.0;
    vec3 d = imageLoad(direct, pixel).rgb;
    vec4 nr = imageLoad(gb_normal_roughness, pixel);
    vec4 bm = imageLoad(gb_base_metallic, pixel);
    float material = imageLoad(gb_emission_material, pixel).w;
    vec3 indirect = vec3(0.0), caustics = vec3(0.0);
    if (hit && pc.sources != 0u) {
        Material m = materials[uint(material + 0.5)];
        Surface s = Surface(bm.rgb, bm.a, nr.w, m.params.z, m.params.w, m.specular_color.rgb,
                            m.emission_transmission.a);
        vec3 v = normalize(pc.eye.xyz - pd.xyz);
        vec3 lambert = gathered_albedo(s, max(dot(nr.xyz, v), 0.0)) / PI;
        if ((pc.sources & FROM_LGV) != 0u) indirect = lgv_indirect(pc.grid, pc.lgv_mode, s, pd.xyz, nr.xyz, v);
        if ((pc.sources & FROM_INDIRECT_IMAGE) != 0u) indirect = lambert * imageLoad(indirect_irradiance, pixel).rgb;
        if ((pc.sources & FROM_CAUSTIC_IMAGE) != 0u) caustics = lambert * imageLoad(caustic_irradiance, pixel).rgb;
    }
    vec3 specular = vec3(0.0), seen = vec3(0.0);
    if ((pc.sources & FROM_SPECULAR_IMAGE) != 0u) {
        specular = imageLoad(specular_radiance, pixel).rgb;
        seen = imageLoad(specular_seen_emission, pixel).rgb;
    }
    Pixel o;
    o.radiance = vec4(d + indirect + caustics + specular, 1.0);
    o.direct = vec4(d + seen, 1.0);
    o.indirect = vec4(indirect + (specular - seen), 1.0);
    o.caustics = vec4(caustics, 1.0);
    o.albedo = hit ? vec4(bm.rgb, 1.0) : vec4(0.0);
    o.normal_depth = hit ? vec4(nr.xyz, pd.w) : vec4(0.0);
    // The samples weigh 1 / samples each in a refined pixel; the first, at the centre, stands for any other.
    float weight = 1.0 / float(pc.samples);
    Pixel sum = Pixel(vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0));
    if (pc.sample_index > 0u) {
        sum = load_pixel(pixel);
    } else if (pc.samples > 1u) {
        bool refine = pc.refine_all != 0u
                      || needs_samples(pixel, size, pd, nr.xyz, material, luminance(o.radiance.rgb));
        refined[i] = refine ? floatBitsToUint(1.0) : 0u;
        if (refine) {
            uint k = atomicAdd(refined_dispatch.w, 1u);
            refined_pixels[k] = i;
            // A workgroup of 64 for every 64 listed pixels, in rows of REFINED_ROW_GROUPS.
            if (k % 64u == 0u) {
                uint group = k / 64u;
                atomicMax(refined_dispatch.x, min(group + 1u, REFINED_ROW_GROUPS));
                atomicMax(refined_dispatch.y, group / REFINED_ROW_GROUPS + 1u);
            }
        }
        if (!refine) weight = 1.0;
    }
    sum.radiance += weight * o.radiance;
    sum.direct += weight * o.direct;
    sum.indirect += weight * o.indirect;
    sum.caustics += weight * o.caustics;
    sum.albedo += weight * o.albedo;
    sum.normal_depth += weight * o.normal_depth;
    store_pixel(pixel, sum);
}
