// Direct light at a surface point: every punctual light shadowed by its distance map (2x2 PCF) or a BVH ray, and
// the emissive surfaces (below), through the glTF BRDF. Declare before including: `lights` (Light[]),
// `emitter_lights` (EmitterLight[]) and `emitter_triangles` (EmitterTriangle[], emitter_lights.glsl), the samplers
// `cube_maps` and `ortho_maps` of the lights' shadow maps, ENVIRONMENT_BINDING (environment.glsl); include lights.glsl,
// distance_map.glsl, bvh.glsl and scene_hits.glsl first.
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

// A point on the emissive triangles [0, count), the triangle chosen by u.x's place in their shares of power and the
// point uniform on it, from where u.x falls within that triangle's share and u.y; u uniform in [0, 1)^2, so a
// stratified set of u gives points stratified over the emitters. `normal`: the triangle's front normal; `surface`
// its EmitterTriangle.radiance.w and `b` the point's barycentrics (emitter_tint). Its probability density per
// area is the triangle's power share over its area: proportional to the emitted luminance.
vec3 emitter_point(uint count, vec2 u, out vec3 normal, out uint surface, out vec2 b) {
    uint i = 0u;
    while (i + 1u < count && emitter_triangles[i].a.w < u.x) ++i;
    EmitterTriangle t = emitter_triangles[i];
    float below = i > 0u ? emitter_triangles[i - 1u].a.w : 0.0;
    float across = clamp((u.x - below) / max(t.a.w - below, 1e-30), 0.0, 1.0);
    normal = normalize(cross(t.b.xyz - t.a.xyz, t.c.xyz - t.a.xyz));
    surface = floatBitsToUint(t.radiance.w);
    float r = sqrt(u.y);
    b = vec2(r * (1.0 - across), r * across);
    return t.a.xyz * (1.0 - r) + t.b.xyz * b.x + t.c.xyz * b.y;
}

// The emission at barycentrics b of an emitter whose light varies over its surface (`surface`: its scene triangle
// + 1, 0 where it does not) relative to the triangle's uniform radiance, which its lights and its irradiance are
// made from (src/scene/emitters.rs): its emissive texture, its vertex colours where unlit, and its alpha, zero
// where a MASK or BLEND emitter is not there for the ray from o along dir (scene_hits.glsl triangle_covers).
// The shadow rays then see a texture's dark parts and a cut-out's holes as they see a shadow.
vec3 emitter_tint(uint surface, vec2 b, vec3 o, vec3 dir) {
    if (surface == 0u) return vec3(1.0);
    uint t = surface - 1u;
    if (!triangle_covers(t, b.x, b.y, o, dir)) return vec3(0.0);
    vec3 uniform_radiance = triangle_emission(t);
    return mix(vec3(0.0), emission_at(t, b.x, b.y) / uniform_radiance, greaterThan(uniform_radiance, vec3(0.0)));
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

// The noise of a ratio estimate of visibility `visible` from `rays` rays, as a share of the unshadowed light:
// binomial, so an overestimate where the rays are stratified.
float visibility_noise(float visible, float rays) {
    return sqrt(max(visible * (1.0 - visible), 0.0) / max(rays, 1.0));
}

// Shadow rays come in batches of `rays`, `batches` of them making one shifted Kronecker lattice of rays x batches
// points in [0, 1)^2 (k / (rays x batches), k / golden ratio): stratified in 2D, and so is every batches-th of them. The
// first batch is the points k = 0 mod batches; the others (traced only where the first finds a light partly
// blocked, and only with batches > 1) are the rest. Point j of the first batch or of the others:
vec2 batch_point(uint j, uint rays, uint batches, bool first, vec2 shift) {
    uint k = first ? j * batches : j + j / (batches - 1u) + 1u;
    return fract(vec2(float(k) / float(rays * batches), float(k) * 0.618034) + shift);
}

// Ray i of a loop over the first batch's points and then, with batches > 1 and where the first batch found a share
// `unblocked` of `all_light` between none and all (below all for the `rest` of the environment, where rays that
// all miss a small opening say none by chance), the others': false where the loop ends; else the ray's lattice
// point `u`, and `taken` the batches traced. One loop with one shadow-ray call site, not a call of it per batch:
// drivers inline every call, so each site is another copy of the BVH traversal.
bool batch_ray(uint i, uint rays, uint batches, vec2 shift, float unblocked, float all_light, bool rest,
               inout uint taken, out vec2 u) {
    u = vec2(0.0);
    if (i >= (batches > 1u ? rays * batches : rays)) return false;
    if (i == rays) {
        if (!(unblocked < all_light && (rest || unblocked > 0.0))) return false;
        taken = batches;
    }
    bool first = i < rays;
    u = batch_point(first ? i : i - rays, rays, batches, first, shift);
    return true;
}

// Rays toward the environment's bright texels, ENV_BRIGHT_RAYS a batch (batch_point over the choice of texel and
// the first coordinate within it): adds the specular part of their light (relative to its density) to `specular`
// and their light's luminance to `all_light`, and to `unblocked` where no geometry blocks them. Returns the
// batches it traced: 1, or `batches` where the first finds the light partly blocked.
uint env_bright_rays(Surface s, vec3 o, vec3 n, vec3 v, vec3 diffuse, uint batches, vec2 shift, inout Rng rng,
                     inout vec3 specular, inout float all_light, inout float unblocked) {
    uint taken = 1u;
    vec2 u;
    for (uint i = 0u; batch_ray(i, ENV_BRIGHT_RAYS, batches, shift, unblocked, all_light, false, taken, u); ++i) {
        float pdf;
        vec3 l = env_sample_bright(u.x, u.y, rng_next(rng), pdf);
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
    return taken;
}

// Rays about n by cos toward the rest of the environment, ENV_REST_RAYS a batch (those near the horizon not
// traced: there a faceted mesh's shading normal sees the neighbouring facets), adding and returning as
// env_bright_rays (the other batches unless all of the first's light is unblocked).
uint env_rest_rays(Surface s, vec3 o, vec3 n, vec3 v, uint batches, vec2 shift, inout float all_light,
                   inout float unblocked) {
    uint taken = 1u;
    vec2 u;
    for (uint i = 0u; batch_ray(i, ENV_REST_RAYS, batches, shift, unblocked, all_light, true, taken, u); ++i) {
        vec3 l = sample_cosine(n, u.x, u.y);
        float nl = dot(n, l);
        // The rest's light has no bright texels (they are env_bright_rays'): a ray that meets one weighs
        // thousands of sky rays, and its shadow would become the sky's.
        if (nl < ENV_GRAZING_COS || env_bright_along(l)) continue;
        float w = luminance(brdf_cos(s, n, v, l) * env_radiance(l)) / nl;
        if (!(w > 0.0)) continue;
        all_light += w;
        if (!trace_any(o, l, 1e30)) unblocked += w;
    }
    return taken;
}

// Reflected radiance toward v of the environment's light at p (shading normal n facing v), rays from `o`: each of
// its two parts by the ratio estimator, as the emitters, its unshadowed light times the share of it that shadow rays
// find unblocked. The bright texels (a sun, softboxes): the diffuse lobe from their irradiance map, the specular one
// summed over the rays drawn from them, and the share of those rays' light; for a small source every ray carries
// about the same light, so a few give it and its shadow. The rest: the diffuse lobe from its irradiance map, the
// specular one from its prefiltered map times the lobe's albedo, and the share of the light of rays about n by cos
// (not by the map: with few rays a ratio of sums of uneven weights is biased, and with the bright texels apart the
// rest is smooth). Each part takes one batch of rays, and `batches` where the first finds a share between none and
// all (the rest: below all, since rays that all miss a small opening, a window, say none by chance). `noise` gains
// the estimate's (visibility_noise times the unshadowed light's luminance).
vec3 environment_light(Surface s, vec3 o, vec3 n, vec3 v, uint batches, inout Rng rng, inout float noise) {
    vec3 radiance = vec3(0.0);
    vec3 diffuse = diffuse_albedo(s) / PI;
    if (env_size.z > 0u) {
        vec3 specular = vec3(0.0);
        float all_light = 0.0, unblocked = 0.0;
        vec2 shift = vec2(rng_next(rng), rng_next(rng));
        uint taken = env_bright_rays(s, o, n, v, diffuse, batches, shift, rng, specular, all_light, unblocked);
        vec3 unshadowed = diffuse * env_bright_irradiance(n) + specular / float(taken * ENV_BRIGHT_RAYS);
        // No ray faced p: the bright texels are at its horizon, their light there next to nothing.
        float visible = all_light > 0.0 ? unblocked / all_light : 0.0;
        radiance += unshadowed * visible;
        noise += luminance(unshadowed) * visibility_noise(visible, float(taken * ENV_BRIGHT_RAYS));
    }
    if (env_weights.x <= 0.0) return radiance;
    vec3 unshadowed = diffuse * env_rest_irradiance(n);
    if (s.roughness * s.roughness >= MIN_ALPHA) {
        unshadowed += rough_specular_albedo(s, max(dot(n, v), 0.0)) * env_rest_prefiltered(reflect(-v, n), s.roughness);
    }
    if (all(equal(unshadowed, vec3(0.0)))) return radiance;
    float all_light = 0.0, unblocked = 0.0;
    vec2 shift = vec2(rng_next(rng), rng_next(rng));
    uint taken = env_rest_rays(s, o, n, v, batches, shift, all_light, unblocked);
    float visible = all_light > 0.0 ? unblocked / all_light : 1.0;
    noise += luminance(unshadowed) * visibility_noise(visible, float(taken * ENV_REST_RAYS));
    return radiance + unshadowed * visible;
}

// Shadow rays to points on the emissive triangles [0, count) (emitter_point of batch_point), `rays` a batch:
// adds the points' light relative to their density (which is proportional to the emitted luminance) to
// `all_light`, and to `unblocked` where no geometry blocks the ray (times the luminance of emitter_tint where the
// emitter's light varies), per channel to `tinted` (times emitter_tint). Returns the batches traced
// (env_bright_rays').
uint emitter_rays(Surface s, vec3 p, vec3 n, vec3 v, float eps, uint count, uint rays, uint batches, vec2 shift,
                  inout float all_light, inout float unblocked, inout vec3 tinted) {
    uint taken = 1u;
    vec2 u;
    for (uint i = 0u; batch_ray(i, rays, batches, shift, unblocked, all_light, false, taken, u); ++i) {
        vec3 normal;
        uint surface;
        vec2 b;
        vec3 d = emitter_point(count, u, normal, surface, b) - p;
        float dist2 = max(dot(d, d), 1e-4 * eps * eps);
        float dist = sqrt(dist2);
        vec3 l = d / dist;
        float w = max(dot(normal, -l), 0.0) * luminance(brdf_cos(s, n, v, l)) / dist2;
        if (w <= 0.0) continue;
        all_light += w;
        if (!trace_any(p + n * eps, l, dist - 4.0 * eps)) {
            vec3 tint = emitter_tint(surface, b, p, l);
            unblocked += surface == 0u ? w : w * luminance(tint);
            tinted += w * tint;
        }
    }
    return taken;
}

// Reflected radiance toward v of the direct light at p (shading normal n facing v) on surface s; rays start `eps`
// off the surface. Punctual lights' shadows from BVH rays when `shadow_rays`, else from their distance maps.
// Emissive surfaces, `emitters` = (first, count, specular count, triangles): with their triangles (w > 0), the
// ratio estimator of Heitz, Hill and McGuire (2018, "Combining analytic direct illumination and stochastic
// shadows"): the unshadowed light, exact for the diffuse part (Lambert's formula over the triangles) and the
// specular part summed over the emitter lights [0, z) (no rays: the same for every sample), times the share of the
// light from y points on the triangles that shadow rays find unblocked. Where none or all are blocked that share is
// exact; only penumbrae are noisy, and there the rays of `batches` samples are traced (y x batches points, one
// lattice), so that where the surface is smooth one sample stands for the pixel (composite.comp). An emitter whose
// light varies (emitter_tint: a texture, alpha) reads as partly blocked wherever it is seen: its pixels take all
// the batches and count its variation as shadow noise. Without triangles
// (too many), the emitter lights [x, x + y) (this sub-pixel sample's set) shadowed by a ray each, and where one
// faces p the next sets up to `batches`. The environment's light is environment_light's, in as many batches.
// `noise`: the luminance of the shadow rays' noise in the result (visibility_noise), which no more samples need
// to bring down.
vec3 direct_light(Surface s, vec3 p, vec3 n, vec3 v, uint light_count, uvec4 emitters, float eps, bool shadow_rays,
                  uint batches, inout Rng rng, out float noise) {
    vec3 radiance = vec3(0.0);
    for (uint i = 0u; i < light_count; ++i) {
        vec3 l;
        vec3 e = incident(lights[i], p, n, eps, shadow_rays, l);
        radiance += e * brdf_cos(s, n, v, l);
    }
    noise = 0.0;
    if (env_present()) radiance += environment_light(s, p + n * eps, n, v, batches, rng, noise);
    if (emitters.y == 0u) return radiance;
    if (emitters.w == 0u) {
        vec3 light = vec3(0.0), shadowed = vec3(0.0);
        uint taken = 0u;
        for (; taken < batches && (taken == 0u || luminance(light) > 0.0); ++taken) {
            uint first = emitters.x + taken * emitters.y;
            for (uint i = first; i < first + emitters.y; ++i) {
                vec3 l;
                float dist;
                vec3 e = emitter_incident(emitter_lights[i], p, n, l, dist);
                if (all(equal(e, vec3(0.0)))) continue;
                vec3 f = e * brdf_cos(s, n, v, l);
                light += f;
                if (!trace_any(p + n * eps, l, dist - 2.0 * eps)) {
                    EmitterLight el = emitter_lights[i];
                    vec2 b = unpackUnorm2x16(floatBitsToUint(el.intensity.w));
                    shadowed += f * emitter_tint(floatBitsToUint(el.pad), b, p, l);
                }
            }
        }
        float y = luminance(light);
        float visible = y > 0.0 ? luminance(shadowed) / y : 1.0;
        noise += y / float(taken) * visibility_noise(visible, float(taken * emitters.y));
        return radiance + shadowed / float(taken);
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
    float all_light = 0.0, unblocked = 0.0;
    vec3 tinted = vec3(0.0);
    vec2 shift = vec2(rng_next(rng), rng_next(rng));
    uint rays = emitters.y
              * emitter_rays(s, p, n, v, eps, emitters.w, emitters.y, batches, shift, all_light, unblocked, tinted);
    float visible;
    vec3 share;
    if (all_light > 0.0) {
        visible = unblocked / all_light;
        share = tinted / all_light;
    } else {
        // No point faces p, though an emitter does (near its horizon): one ray to the one that gives the most.
        vec3 d = brightest - p;
        float dist = length(d);
        visible = dist > 4.0 * eps && !trace_any(p + n * eps, d / dist, dist - 4.0 * eps) ? 1.0 : 0.0;
        share = vec3(visible);
    }
    noise += luminance(unshadowed) * visibility_noise(visible, float(rays));
    return radiance + unshadowed * share;
}

#endif
