// Unshadowed light arriving from punctual lights (KHR_lights_punctual falloffs), shared by every estimator.
#ifndef LIGHTS_GLSL
#define LIGHTS_GLSL
#include "scene.glsl"

// Irradiance-per-unit-cosine from light l at p (W/m2 on a surface facing the light) and the unit direction and
// distance to it (a directional light is infinitely far: distance 1e30).
vec3 punctual_incident(Light l, vec3 p, out vec3 to_light, out float dist) {
    uint type = light_type(l);
    if (type == LIGHT_DIRECTIONAL) {
        to_light = -l.direction_range.xyz;
        dist = 1e30;
        return l.intensity_map.rgb;
    }
    vec3 d = l.position_type.xyz - p;
    float dist2 = max(dot(d, d), 1e-12);
    dist = sqrt(dist2);
    to_light = d / dist;
    float falloff = 1.0 / dist2;
    float range = l.direction_range.w;
    if (range > 0.0) {
        // KHR_lights_punctual's recommended range window.
        float r = dist / range;
        falloff *= clamp(1.0 - r * r * r * r, 0.0, 1.0);
    }
    if (type == LIGHT_SPOT) {
        float cd = dot(-to_light, l.direction_range.xyz);
        float t = clamp((cd - l.cone_ortho.x) * l.cone_ortho.y, 0.0, 1.0);
        falloff *= t * t;
    }
    return l.intensity_map.rgb * falloff;
}

#endif
