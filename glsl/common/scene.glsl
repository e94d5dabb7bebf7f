// GPU layouts of the scene's materials and lights (std430); mirrored by src/scene/gpu.rs.
#ifndef SCENE_GLSL
#define SCENE_GLSL

struct Material {
    vec4 base_color;
    vec4 emission_transmission;   // rgb: emitted radiance, a: transmission factor
    vec4 params;                  // metallic, roughness, ior, specular factor
    vec4 specular_color;          // rgb: KHR_materials_specular colour, a: 1 if KHR_materials_volume
    ivec4 textures;               // xyz: base colour, metallic-roughness, emissive layer in the texture arrays
                                  // (-1 = none); w: sampler, 5 bits per slot: wrap s, wrap t (2 bits each: 0 clamp,
                                  // 1 mirrored repeat, 2 repeat), nearest
    vec4 uv_transform[6];         // per texture slot: (m00, m10, m01, m11), (m02, m12, -, -)
};

const uint LIGHT_POINT = 0u;
const uint LIGHT_SPOT = 1u;
const uint LIGHT_DIRECTIONAL = 2u;

struct Light {
    vec4 position_type;     // xyz: world position; w: LIGHT_* as float
    vec4 direction_range;   // xyz: unit direction the light travels; w: range (0 = infinite)
    vec4 intensity_map;     // rgb: W/sr (point, spot) or W/m2 (directional); w: distance-map layer index
    vec4 cone_ortho;        // spot: cos outer, 1/(cos inner - cos outer); directional: map centre xyz, half size w
};

uint light_type(Light l) { return uint(l.position_type.w + 0.5); }

// uv' = M (u, v, 1) for texture slot `slot` of a material (KHR_texture_transform).
vec2 transform_uv(Material m, uint slot, vec2 uv) {
    vec4 a = m.uv_transform[slot * 2u];
    vec4 b = m.uv_transform[slot * 2u + 1u];
    return vec2(a.x * uv.x + a.z * uv.y + b.x, a.y * uv.x + a.w * uv.y + b.y);
}

#endif
