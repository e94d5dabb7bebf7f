// Virtual point lights on the emissive surfaces (src/scene/emitters.rs EmitterLight), for direct light.
#ifndef EMITTER_LIGHTS_GLSL
#define EMITTER_LIGHTS_GLSL

struct EmitterLight {
    vec3 position;
    float patch_radius2;
    vec3 normal;
    float pad;
    vec4 intensity;
};

#endif
