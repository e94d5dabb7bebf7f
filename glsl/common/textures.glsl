// Material textures for compute passes: layers of two 2D arrays (src/scene/texture_arrays.rs), sRGB for base
// colour and emissive, linear for metallic-roughness and normal maps. Define TEXTURES_SRGB_BINDING and TEXTURES_LINEAR_BINDING
// before including. Wrapping and nearest/bilinear filtering follow each texture's glTF sampler, without mip levels
// (every texture resampled to the arrays' one size, at most 1024 texels a side): the ray passes (photons, the
// reference, what mirrors show) average many rays over each pixel or surface, so the finest level is the unbiased
// choice; the G-buffer's raster samples mip levels (mipmaps.rs).
#ifndef TEXTURES_GLSL
#define TEXTURES_GLSL
#include "scene.glsl"

layout(binding = TEXTURES_SRGB_BINDING) uniform sampler2DArray textures_srgb;
layout(binding = TEXTURES_LINEAR_BINDING) uniform sampler2DArray textures_linear;

// Texel index i of a row of n texels under a glTF wrap mode (0 clamp, 1 mirrored repeat, 2 repeat).
int wrap_texel(int i, int n, uint mode) {
    if (mode == 0u) return clamp(i, 0, n - 1);
    int m = ((i % (2 * n)) + 2 * n) % (2 * n);
    if (mode == 1u) return m < n ? m : 2 * n - 1 - m;
    return m % n;
}

// Bilinear (or nearest) filtering by hand, so that every texture wraps by its own mode at its edges.
vec4 filtered_texel(sampler2DArray array, int layer, vec2 t, uint wrap_s, uint wrap_t, bool nearest) {
    ivec2 n = textureSize(array, 0).xy;
    vec2 x = t * vec2(n) - (nearest ? vec2(0.0) : vec2(0.5));
    ivec2 i0 = ivec2(floor(x));
    vec2 f = nearest ? vec2(0.0) : x - vec2(i0);
    vec4 c[4];
    for (int k = 0; k < 4; ++k) {
        ivec2 i = i0 + ivec2(k & 1, k >> 1);
        c[k] = texelFetch(array, ivec3(wrap_texel(i.x, n.x, wrap_s), wrap_texel(i.y, n.y, wrap_t), layer), 0);
    }
    return mix(mix(c[0], c[1], f.x), mix(c[2], c[3], f.x), f.y);
}

// Texture slot 0 (base colour), 1 (metallic-roughness) or 2 (emissive) of material m at uv; white without one.
vec4 material_texture(Material m, uint slot, vec2 uv0, vec2 uv1) {
    int layer = m.textures[slot];
    if (layer < 0) return vec4(1.0);
    uint bits = uint(m.textures.w) >> (5u * slot);
    vec2 t = transform_uv(m, slot, slot_uv(m, slot, uv0, uv1));
    bool nearest = (bits & 16u) != 0u;
    return slot == 1u ? filtered_texel(textures_linear, layer, t, bits & 3u, (bits >> 2u) & 3u, nearest)
                      : filtered_texel(textures_srgb, layer, t, bits & 3u, (bits >> 2u) & 3u, nearest);
}

// The shading normal n turned by material m's normal map at (uv0, uv1) with tangent t (unchanged without one).
vec3 material_normal(Material m, vec2 uv0, vec2 uv1, vec3 n, vec4 t) {
    int layer = m.normal_texture.x;
    if (layer < 0) return n;
    uint bits = uint(m.normal_texture.y);
    vec2 uv = transform_uv(m, 3u, slot_uv(m, 3u, uv0, uv1));
    vec3 texel = filtered_texel(textures_linear, layer, uv, bits & 3u, (bits >> 2u) & 3u, (bits & 16u) != 0u).rgb;
    return normal_mapped(n, t, texel, intBitsToFloat(m.normal_texture.z));
}

#endif
