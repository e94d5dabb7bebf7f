// Unshadowed light arriving from punctual lights (KHR_lights_punctual falloffs), shared by every estimator.
#ifndef LIGHTS_GLSL
#define LIGHTS_GLSL
#include "scene.glsl"

// KHR_lights_punctual's recommended range window of point or spot light l at distance `dist` (1 without a range):
// a falloff of the light arriving there, which the photons' flux takes at their first hit as direct light does.
float range_window(Light l, float dist) {
    float range = l.direction_range.w;
    if (range <= 0.0) return 1.0;
    float r = dist / range;
    return clamp(1.0 - r * r * r * r, 0.0, 1.0);
}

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
    falloff *= range_window(l, dist);
    if (type == LIGHT_SPOT) {
        float cd = dot(-to_light, l.direction_range.xyz);
        float t = clamp((cd - l.cone_ortho.x) * l.cone_ortho.y, 0.0, 1.0);
        falloff *= t * t;
    }
    return l.intensity_map.rgb * falloff;
}

#endif
