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
    ivec4 normal_texture;         // the normal map (slot 3): layer (-1 = none), sampler bits as above, scale (bits);
                                  // w: the slots (bit k for slot k) that read TEXCOORD_1
    vec4 uv_transform[8];         // per texture slot: (m00, m10, m01, m11), (m02, m12, -, -)
    vec4 alpha;                   // x: ALPHA_* mode, y: MASK's cutoff; z: 1 where unlit (KHR_materials_unlit: the
                                  // emission is the base colour, so COLOR_0 multiplies it too)
};

// What the vertex colour `color` (COLOR_0) does to m's emission: nothing, but where m is unlit.
vec3 emission_tint(Material m, vec3 color) {
    return m.alpha.z > 0.5 ? color : vec3(1.0);
}

// glTF alphaMode (src/scene/mod.rs AlphaMode): the base colour's alpha is ignored, cuts the surface at the cutoff,
// or is the probability that the surface is there (light passes straight through where it is not).
const uint ALPHA_OPAQUE = 0u;
const uint ALPHA_MASK = 1u;
const uint ALPHA_BLEND = 2u;

// Whether m's surface, of coverage `alpha` there, is there for a sample whose uniform number is u.
bool alpha_covers(Material m, float alpha, float u) {
    uint mode = uint(m.alpha.x + 0.5);
    return mode == ALPHA_OPAQUE || (mode == ALPHA_MASK ? alpha >= m.alpha.y : u < alpha);
}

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
// The shading normal n turned by a tangent-space normal map texel (rgb in [0, 1]) of `scale`, with the vertex
// tangent t (xyz, w the bitangent's sign): n' = normalize(T x + B y + n z), T made orthogonal to n (glTF 2.0).
vec3 normal_mapped(vec3 n, vec4 t, vec3 texel, float scale) {
    vec3 m = (2.0 * texel - 1.0) * vec3(scale, scale, 1.0);
    vec3 tangent = t.xyz - n * dot(n, t.xyz);
    if (dot(tangent, tangent) < 1e-12) return n;
    tangent = normalize(tangent);
    vec3 bitangent = cross(n, tangent) * (t.w < 0.0 ? -1.0 : 1.0);
    vec3 mapped = tangent * m.x + bitangent * m.y + n * m.z;
    return dot(mapped, mapped) > 0.0 ? normalize(mapped) : n;
}

// The texture coordinates slot `slot` of m reads, of the two sets.
vec2 slot_uv(Material m, uint slot, vec2 uv0, vec2 uv1) {
    return ((uint(m.normal_texture.w) >> slot) & 1u) != 0u ? uv1 : uv0;
}

vec2 transform_uv(Material m, uint slot, vec2 uv) {
    vec4 a = m.uv_transform[slot * 2u];
    vec4 b = m.uv_transform[slot * 2u + 1u];
    return vec2(a.x * uv.x + a.z * uv.y + b.x, a.y * uv.x + a.w * uv.y + b.y);
}

#endif
