#version 460
#extension GL_GOOGLE_include_directive : require
// The splatting baseline (src/passes/splat.rs): every photon arrival after at least one scattering event is a
// screen-space quad covering its kernel disc of world radius r around the hit; six vertices per record slot,
// unused slots and first hits (direct light, which the direct pass computes) collapse to nothing.
#include "photon_records.glsl"

layout(std430, binding = 0) readonly buffer Records { PhotonRecord records[]; };

layout(push_constant) uniform Push {
    mat4 view_projection;
    vec4 eye_radius;   // xyz: camera position; w: kernel radius r (m)
} pc;

layout(location = 0) flat out vec3 photon_position;
layout(location = 1) flat out vec3 photon_normal;
layout(location = 2) flat out vec4 photon_flux_kind;  // w: 1 for a caustic arrival (L S+ D), else 0

const vec2 CORNERS[6] = vec2[6](vec2(-1, -1), vec2(1, -1), vec2(1, 1), vec2(-1, -1), vec2(1, 1), vec2(-1, 1));

void main() {
    PhotonRecord r = records[gl_VertexIndex / 6];
    gl_Position = vec4(2.0, 2.0, 2.0, 1.0);  // outside the view volume: clipped
    if (r.flags == PHOTON_UNUSED || (r.flags & PHOTON_BOUNCES_MASK) == 0u) return;
    float radius = pc.eye_radius.w;
    // The screen rectangle around the projections of the 8 corners of the disc's bounding cube (conservative
    // also off-axis, where perspective stretches the disc); a disc reaching the camera plane is left out.
    vec2 lo = vec2(1e30), hi = vec2(-1e30);
    for (int i = 0; i < 8; ++i) {
        vec3 corner = r.position + radius * vec3(i & 1, (i >> 1) & 1, i >> 2) * 2.0 - radius;
        vec4 clip = pc.view_projection * vec4(corner, 1.0);
        if (clip.w <= 1e-6) return;
        lo = min(lo, clip.xy / clip.w);
        hi = max(hi, clip.xy / clip.w);
    }
    vec2 corner = CORNERS[gl_VertexIndex % 6] * 0.5 + 0.5;
    gl_Position = vec4(mix(lo, hi, corner), 0.5, 1.0);
    photon_position = r.position;
    photon_normal = r.normal;
    bool caustic = (r.flags & PHOTON_SPECULAR_ONLY) != 0u;
    photon_flux_kind = vec4(r.flux, caustic ? 1.0 : 0.0);
}
