// Direct light at a surface point: every punctual light shadowed by its distance map (2x2 PCF) or a BVH ray, and
// the emissive surfaces (below), through the glTF BRDF. Declare before including: `lights` (Light[]),
// `emitter_lights` (EmitterLight[]) and `emitter_triangles` (EmitterTriangle[], emitter_lights.glsl), the samplers
// `cube_maps` and `ortho_maps` of the lights' shadow maps, ENVIRONMENT_BINDING (environment.glsl); include lights.glsl,
// distance_map.glsl and bvh.glsl first.
#ifndef DIRECT_LIGHT_GLSL
#define DIRECT_LIGHT_GLSL
#include "random.glsl"
#include "bsdf.glsl"
#include "environment.glsl"

// Shadow rays per sub-pixel sample toward the environment's bright texels, and toward the rest of it.
const uint ENV_BRIGHT_RAYS = 4u;
const uint ENV_REST_RAYS = 8u;
// Rays to the rest of the environment closer to the horizon than this (cos) are not traced.
const float ENV_GRAZING_COS = 0.1;

// Light from emitter light e arriving at p (normal n) along unit `to_light`, `dist` away, unshadowed: the Lambertian
// patch's intensity toward p over d^2 + patch radius^2 (exact on a disc's axis); zero unless the light and the
// surface at p face each other.
vec3 emitter_incident(EmitterLight e, vec3 p, vec3 n, out vec3 to_light, out float dist) {
    vec3 d = e.position - p;
    float dist2 = dot(d, d);
    dist = sqrt(dist2);
    to_light = d / max(dist, 1e-30);
    float facing = dot(e.normal, -to_light);
    if (facing <= 0.0 || dot(n, to_light) <= 0.0) return vec3(0.0);
    return e.intensity.rgb * facing / (dist2 + e.patch_radius2);
}

// A point on the emissive triangles [0, count), the triangle chosen by its share of power and the point uniform on
// it, for u uniform in [0, 1)^3. `normal`: the triangle's front normal. Its probability density per area is the
// triangle's power share over its area: proportional to the emitted luminance.
vec3 emitter_point(uint count, vec3 u, out vec3 normal) {
    uint i = 0u;
    while (i + 1u < count && emitter_triangles[i].a.w < u.x) ++i;
    EmitterTriangle t = emitter_triangles[i];
    normal = normalize(cross(t.b.xyz - t.a.xyz, t.c.xyz - t.a.xyz));
    float r = sqrt(u.y);
    return t.a.xyz * (1.0 - r) + t.b.xyz * (r * (1.0 - u.z)) + t.c.xyz * (r * u.z);
}

// Unshadowed irradiance at p (normal n) from the emissive triangles [0, emitter_triangle_count), and `brightest`,
// a point that p sees of the triangle giving the most.
vec3 emitter_irradiance(vec3 p, vec3 n, uint emitter_triangle_count, out vec3 brightest) {
    vec3 irradiance = vec3(0.0);
    float most = 0.0;
    brightest = p;
    for (uint i = 0u; i < emitter_triangle_count; ++i) {
        EmitterTriangle t = emitter_triangles[i];
        vec3 centre;
        vec3 e = t.radiance.rgb * triangle_irradiance(t.a.xyz, t.b.xyz, t.c.xyz, p, n, centre);
        irradiance += e;
        float y = luminance(e);
        if (y > most) {
            most = y;
            brightest = centre;
        }
    }
    return irradiance;
}

// Light arriving from `l` at p (normal n) along unit `to_light`, shadowed by a BVH ray from `eps` off the surface
// when `shadow_rays`, else by the light's distance map.
vec3 incident(Light l, vec3 p, vec3 n, float eps, bool shadow_rays, out vec3 to_light) {
    float dist;
    vec3 e = punctual_incident(l, p, to_light, dist);
    if (all(equal(e, vec3(0.0))) || dot(n, to_light) <= 0.0) return vec3(0.0);
    if (shadow_rays) return trace_any(p + n * eps, to_light, dist - 2.0 * eps) ? vec3(0.0) : e;
    uint map = uint(l.intensity_map.w + 0.5);
    if (light_type(l) == LIGHT_DIRECTIONAL) {
        return e * ortho_visibility(ortho_maps, map, l.direction_range.xyz, l.cone_ortho.xyz, l.cone_ortho.w, p, n);
    }
    return e * cube_visibility(cube_maps, map, l.position_type.xyz, p, n);
}

// Reflected radiance toward v of the environment's light at p (shading normal n facing v), rays from `o`: each of
// its two parts by the ratio estimator, as the emitters, its unshadowed light times the share of it that shadow rays
// find unblocked. The bright texels (a sun, softboxes): the diffuse lobe from their irradiance map, the specular one
// summed over ENV_BRIGHT_RAYS directions drawn from them, and the share of those rays' light; for a small source
// every ray carries about the same light, so a few give it and its shadow. The rest: the diffuse lobe from its
// irradiance map, the specular one from its prefiltered map times the lobe's albedo, and the share of the light of
// ENV_REST_RAYS rays about n by cos (not by the map: with few rays a ratio of sums of uneven weights is biased, and
// with the bright texels apart the rest is smooth). `varies`: another sample's rays would give another value.
vec3 environment_light(Surface s, vec3 o, vec3 n, vec3 v, inout Rng rng, inout bool varies) {
    vec3 radiance = vec3(0.0);
    vec3 diffuse = diffuse_albedo(s) / PI;
    if (env_size.z > 0u) {
        vec3 specular = vec3(0.0);
        float all_light = 0.0, unblocked = 0.0;
        for (uint k = 0u; k < ENV_BRIGHT_RAYS; ++k) {
            float pdf;
            vec3 l = env_sample_bright((float(k) + rng_next(rng)) / float(ENV_BRIGHT_RAYS), rng_next(rng), rng_next(rng),
                                       pdf);
            float nl = dot(n, l);
            if (pdf <= 0.0 || nl <= 0.0) continue;
            vec3 light = env_radiance(l) / pdf;
            vec3 f = brdf_cos(s, n, v, l);
            specular += max(f - diffuse * nl, vec3(0.0)) * light;
            float w = luminance(f * light);
            if (!(w > 0.0)) continue;
            all_light += w;
            if (!trace_any(o, l, 1e30)) unblocked += w;
        }
        vec3 unshadowed = diffuse * env_bright_irradiance(n) + specular / float(ENV_BRIGHT_RAYS);
        // No ray faced p: the bright texels are at its horizon, their light there next to nothing.
        float visible = all_light > 0.0 ? unblocked / all_light : 0.0;
        radiance += unshadowed * visible;
        varies = varies || (visible > 0.0 && visible < 1.0);
    }
    if (env_weights.x <= 0.0) return radiance;
    vec3 unshadowed = diffuse * env_rest_irradiance(n);
    if (s.roughness * s.roughness >= MIN_ALPHA) {
        unshadowed += rough_specular_albedo(s, max(dot(n, v), 0.0)) * env_rest_prefiltered(reflect(-v, n), s.roughness);
    }
    if (all(equal(unshadowed, vec3(0.0)))) return radiance;
    float all_light = 0.0, unblocked = 0.0;
    for (uint k = 0u; k < ENV_REST_RAYS; ++k) {
        vec3 l = sample_cosine(n, (float(k) + rng_next(rng)) / float(ENV_REST_RAYS), rng_next(rng));
        float nl = dot(n, l);
        // Near the horizon a faceted mesh's shading normal sees the neighbouring facets.
        if (nl < ENV_GRAZING_COS) continue;
        float w = luminance(brdf_cos(s, n, v, l) * env_radiance(l)) / nl;
        if (!(w > 0.0)) continue;
        all_light += w;
        if (!trace_any(o, l, 1e30)) unblocked += w;
    }
    float visible = all_light > 0.0 ? unblocked / all_light : 1.0;
    // Rays that all miss a small opening (a window) say 0 by chance: only an open sky is the same for every sample.
    varies = varies || visible < 1.0;
    return radiance + unshadowed * visible;
}

// Reflected radiance toward v of the direct light at p (shading normal n facing v) on surface s; rays start `eps`
// off the surface. Punctual lights' shadows from BVH rays when `shadow_rays`, else from their distance maps.
// Emissive surfaces, `emitters` = (first, count, specular count, triangles): with their triangles (w > 0), the
// ratio estimator of Heitz, Hill and McGuire (2018, "Combining analytic direct illumination and stochastic
// shadows"): the unshadowed light, exact for the diffuse part (Lambert's formula over the triangles) and the
// specular part summed over the emitter lights [0, z) (no rays: the same for every sample), times the share of the
// light from y points on the triangles (drawn from `rng`) that shadow rays find unblocked. Where none or all are
// blocked that share is exact; only penumbrae are noisy. Without triangles (too many), the emitter lights
// [x, x + y) (this sub-pixel sample's set), shadowed by a ray each. `varies`: another sample's emitter rays would
// give p another value (composite.comp refines the pixel). The environment's light is environment_light's.
vec3 direct_light(Surface s, vec3 p, vec3 n, vec3 v, uint light_count, uvec4 emitters, float eps, bool shadow_rays,
                  inout Rng rng, out bool varies) {
    vec3 radiance = vec3(0.0);
    for (uint i = 0u; i < light_count; ++i) {
        vec3 l;
        vec3 e = incident(lights[i], p, n, eps, shadow_rays, l);
        radiance += e * brdf_cos(s, n, v, l);
    }
    varies = false;
    if (env_present()) radiance += environment_light(s, p + n * eps, n, v, rng, varies);
    if (emitters.y == 0u) return radiance;
    if (emitters.w == 0u) {
        for (uint i = emitters.x; i < emitters.x + emitters.y; ++i) {
            vec3 l;
            float dist;
            vec3 e = emitter_incident(emitter_lights[i], p, n, l, dist);
            if (all(equal(e, vec3(0.0)))) continue;
            varies = true;
            if (!trace_any(p + n * eps, l, dist - 2.0 * eps)) radiance += e * brdf_cos(s, n, v, l);
        }
        return radiance;
    }
    vec3 diffuse = diffuse_albedo(s) / PI;
    vec3 specular = vec3(0.0);
    for (uint i = 0u; i < emitters.z; ++i) {
        vec3 l;
        float dist;
        vec3 e = emitter_incident(emitter_lights[i], p, n, l, dist);
        if (all(equal(e, vec3(0.0)))) continue;
        specular += max(e * (brdf_cos(s, n, v, l) - diffuse * dot(n, l)), vec3(0.0));
    }
    specular *= float(emitters.y) / float(max(emitters.z, 1u));
    vec3 brightest;
    vec3 unshadowed = diffuse * emitter_irradiance(p, n, emitters.w, brightest) + specular;
    if (all(equal(unshadowed, vec3(0.0)))) return radiance;
    // The points' light relative to their density (which is proportional to the emitted luminance).
    float all_light = 0.0, unblocked = 0.0;
    for (uint k = 0u; k < emitters.y; ++k) {
        vec3 u = vec3((float(k) + rng_next(rng)) / float(emitters.y), rng_next(rng), rng_next(rng));
        vec3 normal;
        vec3 d = emitter_point(emitters.w, u, normal) - p;
        float dist2 = max(dot(d, d), 1e-4 * eps * eps);
        float dist = sqrt(dist2);
        vec3 l = d / dist;
        float w = max(dot(normal, -l), 0.0) * luminance(brdf_cos(s, n, v, l)) / dist2;
        if (w <= 0.0) continue;
        all_light += w;
        if (!trace_any(p + n * eps, l, dist - 4.0 * eps)) unblocked += w;
    }
    float visible;
    if (all_light > 0.0) {
        visible = unblocked / all_light;
    } else {
        // No point faces p, though an emitter does (near its horizon): one ray to the one that gives the most.
        vec3 d = brightest - p;
        float dist = length(d);
        visible = dist > 4.0 * eps && !trace_any(p + n * eps, d / dist, dist - 4.0 * eps) ? 1.0 : 0.0;
    }
    varies = visible > 0.0 && visible < 1.0;
    return radiance + unshadowed * visible;
}

#endif
