// Direct light at a surface point: every punctual light shadowed by its distance map (2x2 PCF) or a BVH ray, and
// every emitter light shadowed by a BVH ray, through the glTF BRDF. Declare before including: `lights` (Light[]),
// `emitter_lights` (EmitterLight[], emitter_lights.glsl), the samplers `cube_maps` and `ortho_maps` of the
// lights' shadow maps; include lights.glsl, distance_map.glsl and bvh.glsl first.
#ifndef DIRECT_LIGHT_GLSL
#define DIRECT_LIGHT_GLSL

// Light from emitter light e arriving at p (normal n) along unit `to_light`, shadowed by a BVH ray from `eps`
// off the surface: the Lambertian patch's intensity toward p over d^2 + patch radius^2 (exact on a disc's axis).
// `faces`: the light and the surface at p face each other (whether or not an occluder is between them).
vec3 emitter_incident(EmitterLight e, vec3 p, vec3 n, float eps, out vec3 to_light, out bool faces) {
    vec3 d = e.position - p;
    float dist2 = dot(d, d);
    float dist = sqrt(dist2);
    to_light = d / max(dist, 1e-30);
    float facing = dot(e.normal, -to_light);
    faces = facing > 0.0 && dot(n, to_light) > 0.0;
    if (!faces || trace_any(p + n * eps, to_light, dist - 2.0 * eps)) return vec3(0.0);
    return e.intensity.rgb * facing / (dist2 + e.patch_radius2);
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

// Reflected radiance toward v of the direct light at p (shading normal n facing v) on surface s, with the emitter
// lights [emitter_first, emitter_first + emitter_light_count) (one sub-pixel sample's set); rays start `eps` off
// the surface. Punctual lights' shadows from BVH rays when `shadow_rays`, else from their distance maps.
// `by_emitters`: some emitter light faces p (the sub-pixel samples' other sets of emitter lights would give
// another estimate of its light).
vec3 direct_light(Surface s, vec3 p, vec3 n, vec3 v, uint light_count, uint emitter_first, uint emitter_light_count,
                  float eps, bool shadow_rays, out bool by_emitters) {
    vec3 radiance = vec3(0.0);
    for (uint i = 0u; i < light_count; ++i) {
        vec3 l;
        vec3 e = incident(lights[i], p, n, eps, shadow_rays, l);
        radiance += e * brdf_cos(s, n, v, l);
    }
    by_emitters = false;
    for (uint i = 0u; i < emitter_light_count; ++i) {
        vec3 l;
        bool faces;
        vec3 e = emitter_incident(emitter_lights[emitter_first + i], p, n, eps, l, faces);
        by_emitters = by_emitters || faces;
        radiance += e * brdf_cos(s, n, v, l);
    }
    return radiance;
}

#endif
