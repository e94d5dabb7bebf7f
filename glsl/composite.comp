#version 460
#extension GL_GOOGLE_include_directive : require
// Composite: the final radiance and the AOVs, packed per pixel for one readback copy.
// radiance = emission + direct + indirect + caustics; indirect and caustics are the diffuse albedo / pi times an
// irradiance: for indirect, the LGV's at the pixel's surface (src/passes/lgv.rs: cell intensity / s^2 is
// radiance; E = max(0, <L, C(-n)>), looked up trilinearly half a cell off the surface along n, where the
// injection put the surface's own light) or a screen-space one (the splatting baseline); for caustics a
// screen-space one.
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
layout(std430, binding = 4) writeonly buffer Out { Pixel pixels[]; };
layout(std430, binding = 5) readonly buffer LgvCells { vec4 lgv_cells[]; };
layout(std430, binding = 6) readonly buffer Materials { Material materials[]; };
layout(binding = 7, rgba32f) uniform readonly image2D gb_emission_material;
layout(binding = 8, rgba32f) uniform readonly image2D indirect_irradiance;
layout(binding = 9, rgba32f) uniform readonly image2D caustic_irradiance;

// Sources of indirect light (bits of Push.sources).
const uint FROM_LGV = 1u;
const uint FROM_INDIRECT_IMAGE = 2u;
const uint FROM_CAUSTIC_IMAGE = 4u;

layout(push_constant) uniform Push {
    LgvGrid grid;
    uint sources;
} pc;

// Irradiance (W/m2, per channel) at p with normal n from the LGV.
vec3 lgv_irradiance(vec3 p, vec3 n) {
    float s = pc.grid.origin_cell.w;
    vec3 c = clamp(lgv_cell_coords(pc.grid, p + 0.5 * s * n), vec3(0.0), vec3(pc.grid.dims.xyz) - 1.0);
    // The grid has at least 3 cells per axis (a cell of margin on each side).
    ivec3 c0 = clamp(ivec3(floor(c)), ivec3(0), ivec3(pc.grid.dims.xyz) - 2);
    vec3 f = c - vec3(c0);
    vec4 cosine = sh_clamped_cosine(-n);
    vec3 e = vec3(0.0);
    for (int i = 0; i < 8; ++i) {
        ivec3 o = ivec3(i & 1, (i >> 1) & 1, i >> 2);
        ivec3 cell = c0 + o;
        vec3 w3 = mix(1.0 - f, f, vec3(o));
        float w = w3.x * w3.y * w3.z;
        uint base = 3u * lgv_index(pc.grid, cell);
        for (int k = 0; k < 3; ++k) e[k] += w * dot(lgv_cells[base + uint(k)], cosine);
    }
    return max(e, vec3(0.0)) / (s * s);
}

void main() {
    ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(direct);
    if (any(greaterThanEqual(pixel, size))) return;
    vec4 pd = imageLoad(gb_position_depth, pixel);
    bool hit = pd.w > 0.0;
    vec3 d = imageLoad(direct, pixel).rgb;
    vec4 nr = imageLoad(gb_normal_roughness, pixel);
    vec4 bm = imageLoad(gb_base_metallic, pixel);
    vec3 indirect = vec3(0.0), caustics = vec3(0.0);
    if (hit && pc.sources != 0u) {
        Material m = materials[uint(imageLoad(gb_emission_material, pixel).w + 0.5)];
        Surface s = Surface(bm.rgb, bm.a, nr.w, m.params.z, m.params.w, m.specular_color.rgb,
                            m.emission_transmission.a);
        vec3 lambert = diffuse_albedo(s) / PI;
        if ((pc.sources & FROM_LGV) != 0u) indirect = lambert * lgv_irradiance(pd.xyz, nr.xyz);
        if ((pc.sources & FROM_INDIRECT_IMAGE) != 0u) indirect = lambert * imageLoad(indirect_irradiance, pixel).rgb;
        if ((pc.sources & FROM_CAUSTIC_IMAGE) != 0u) caustics = lambert * imageLoad(caustic_irradiance, pixel).rgb;
    }
    Pixel o;
    o.radiance = vec4(d + indirect + caustics, 1.0);
    o.direct = vec4(d, 1.0);
    o.indirect = vec4(indirect, 1.0);
    o.caustics = vec4(caustics, 1.0);
    o.albedo = hit ? vec4(bm.rgb, 1.0) : vec4(0.0);
    o.normal_depth = hit ? vec4(nr.xyz, pd.w) : vec4(0.0);
    pixels[pixel.y * size.x + pixel.x] = o;
}
