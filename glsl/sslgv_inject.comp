#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
// SSLGV injection: every caustic photon arrival (only delta events since the light, then a surface with a diffuse
// albedo: L S+ D) that the camera sees goes to its pixel: the G-buffer there must be the same surface (its plane
// within `tolerance` of the photon, facing the same way). Its flux is added in 64-bit fixed point, per channel.
#include "photon_records.glsl"
#include "screen.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Records { PhotonRecord records[]; };
layout(std430, binding = 1) buffer Flux { int64_t flux_fixed[]; };
layout(binding = 2, rgba32f) uniform readonly image2D gb_position_depth;
layout(binding = 3, rgba32f) uniform readonly image2D gb_normal_roughness;

layout(push_constant) uniform Push {
    ScreenCamera camera;
    uint slots;
    float scale;      // fixed-point units per W
    float tolerance;  // m
} pc;

void main() {
    uint i = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x + gl_GlobalInvocationID.x;
    if (i >= pc.slots) return;
    PhotonRecord r = records[i];
    if (r.flags == PHOTON_UNUSED || (r.flags & PHOTON_SPECULAR_ONLY) == 0u || (r.flags & PHOTON_BOUNCES_MASK) == 0u
        || r.albedo == 0u) {
        return;
    }
    ivec2 size = imageSize(gb_position_depth);
    ivec2 pixel = screen_pixel(pc.camera, r.position, size);
    if (pixel.x < 0) return;
    vec4 pd = imageLoad(gb_position_depth, pixel);
    vec3 n = imageLoad(gb_normal_roughness, pixel).xyz;
    // The pixel's centre sees its surface up to half a footprint away from the photon: compare planes.
    if (!(pd.w > 0.0) || abs(dot(pd.xyz - r.position, n)) > pc.tolerance || dot(n, r.normal) < 0.5) return;
    uint base = 3u * uint(pixel.y * size.x + pixel.x);
    for (uint k = 0u; k < 3u; ++k) atomicAdd(flux_fixed[base + k], int64_t(round(r.flux[k] * pc.scale)));
}
