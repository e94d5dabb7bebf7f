#version 460
#extension GL_GOOGLE_include_directive : require
// Writes the G-buffer of the camera; every draw is one material, with its textures bound.
#include "scene.glsl"
#include "brdf.glsl"

// The pipeline of MASK and BLEND materials: discards where the surface is not there (without this, the
// driver tests depth before shading, so later sub-pixel samples skip the pixels that are not refined).
layout(constant_id = 0) const bool ALPHA_TESTED = false;

layout(location = 0) in vec3 world_position;
layout(location = 1) in vec3 world_normal;
// Texture slots 0-3's coordinates and the normal map's presence and scale, from gbuffer.vert (not from the
// material: see there).
layout(location = 2) in vec4 slot_uv01;
layout(location = 3) in vec4 vertex_color;
layout(location = 4) in vec4 vertex_tangent;
layout(location = 5) in vec4 slot_uv23;
layout(location = 6) flat in vec2 normal_map;

layout(location = 0) out vec4 out_position_depth;   // xyz world position, w view depth (0 = nothing hit)
layout(location = 1) out vec4 out_normal_roughness; // shading normal facing the viewer, roughness
layout(location = 2) out vec4 out_base_metallic;    // linear base colour, metallic
layout(location = 3) out vec4 out_emission_material;// emitted radiance toward the camera, material index

layout(std430, binding = 0) readonly buffer Materials { Material materials[]; };
// The draw's material textures (base colour, metallic-roughness, emissive), white where the material has none.
layout(binding = 1) uniform sampler2D base_color_texture;
layout(binding = 2) uniform sampler2D metallic_roughness_texture;
layout(binding = 3) uniform sampler2D emissive_texture;
// Its normal map (only read where the material has one).
layout(binding = 4) uniform sampler2D normal_texture;

layout(push_constant) uniform Push {
    mat4 view_projection;
    vec4 eye;
    vec4 forward;
    uint material;
    // Variance per axis (in pixels^2) of the pixel filter's share this sample stands for: widens GGX lobes by the
    // normal's variation over it (0: no specular antialiasing).
    float normal_variance;
    // BLEND coverage: this sub-pixel sample of the frame's. Sample k keeps a fragment where alpha exceeds
    // (k + r) / samples, r fixed per pixel: a pixel's samples cover the fraction alpha within 1 / samples.
    uint sample_index;
    uint samples;
} pc;

// A number in [0, 1) per pixel, the same for every frame.
float pixel_number(uvec2 p) {
    uint h = (p.x * 0x8da6b343u) ^ (p.y * 0xd8163841u);
    h = (h ^ (h >> 16u)) * 0x45d9f3bu;
    h ^= h >> 16u;
    return float(h >> 8u) / 16777216.0;
}

// Geometric specular antialiasing (Tokuyoshi and Kaplanyan 2019, "Improved geometric specular antialiasing"):
// GGX alpha^2 plus twice the variance of the normal over the filter footprint (its screen derivatives times the
// filter's variance per axis), the addition at most KAPPA; GGX stays normalised, so the reflected energy is kept
// and only spread. Delta mirrors stay mirrors: the specular pass follows them.
const float SPECULAR_AA_KAPPA = 0.18;

// `du`, `dv`: the normal's screen derivatives, taken in uniform control flow by the caller (helper invocations
// read the material's roughness as 0 on lavapipe and would leave this function early).
float filtered_roughness(float roughness, vec3 du, vec3 dv) {
    if (pc.normal_variance <= 0.0 || roughness * roughness < MIN_ALPHA) return roughness;
    float widening = min(2.0 * pc.normal_variance * (dot(du, du) + dot(dv, dv)), SPECULAR_AA_KAPPA);
    float alpha2 = roughness * roughness * roughness * roughness;
    return sqrt(sqrt(clamp(alpha2 + widening, 0.0, 1.0)));
}

void main() {
    Material m = materials[pc.material];
    // Textures are mipmapped and sampled by this fragment's footprint; each of n sub-pixel samples stands for
    // 1 / n of the pixel, so its footprint is 1 / sqrt(n) as wide (the n together filter the pixel's area).
    float lod_bias = -0.5 * log2(float(max(pc.samples, 1u)));
    vec4 base = m.base_color * texture(base_color_texture, slot_uv01.xy, lod_bias) * vertex_color;
    if (ALPHA_TESTED) {
        float u = (float(pc.sample_index) + pixel_number(uvec2(gl_FragCoord.xy))) / float(max(pc.samples, 1u));
        if (!alpha_covers(m, base.a, u)) discard;
    }
    vec4 mr = texture(metallic_roughness_texture, slot_uv01.zw, lod_bias);
    vec3 emission = m.emission_transmission.rgb * texture(emissive_texture, slot_uv23.xy, lod_bias).rgb
                  * emission_tint(m, vertex_color.rgb);

    vec3 to_eye = pc.eye.xyz - world_position;
    vec3 n = normalize(world_normal);
    if (normal_map.x > 0.5) {
        vec3 texel = texture(normal_texture, slot_uv23.zw, lod_bias).rgb;
        n = normal_mapped(n, vertex_tangent, texel, normal_map.y);
    }
    // The normal's variation over the pixel, before it is turned to face the viewer: where a quad straddles the
    // point at which it turns away, the turned normal's derivative would be twice the normal, not its variation.
    vec3 du = dFdx(n), dv = dFdy(n);
    // Surfaces reflect on both sides (as the reference assumes): shade with the normal facing the viewer.
    if (dot(n, to_eye) < 0.0) n = -n;

    out_position_depth = vec4(world_position, dot(-to_eye, pc.forward.xyz));
    out_normal_roughness = vec4(n, filtered_roughness(clamp(m.params.y * mr.g, 0.0, 1.0), du, dv));
    out_base_metallic = vec4(base.rgb, clamp(m.params.x * mr.b, 0.0, 1.0));
    // glTF front faces are counter-clockwise. Vulkan decides facing in framebuffer coordinates (y down) and the
    // camera projection flips clip-space y, so the flips cancel and CCW front faces are gl_FrontFacing under
    // FrontFace::COUNTER_CLOCKWISE (tests/emission.rs checks both windings).
    out_emission_material = vec4(gl_FrontFacing ? emission : vec3(0.0), float(pc.material));
}
