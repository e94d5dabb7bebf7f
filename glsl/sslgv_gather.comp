#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
// One SSLGV gathering step (mode 1): every pixel takes, from itself and its 4 neighbours, the share of their flux
// each sends it. A pixel sends to itself and to each neighbour that is the same surface (both hit, within
// `radius` of each other in world space, normals within 25 degrees), in equal shares: the flux a pixel holds is
// passed on whole (flux conservation), and never across depth or normal edges. Mode 0 starts the steps from the
// injected fixed-point flux; mode 2 ends them, turning each pixel's flux into irradiance (W/m2) over the world
// area it sees.
#include "screen.glsl"
layout(local_size_x = 8, local_size_y = 8) in;

layout(std430, binding = 0) readonly buffer Injected { int64_t flux_fixed[]; };
layout(std430, binding = 1) readonly buffer Source { vec4 source[]; };
layout(std430, binding = 2) writeonly buffer Target { vec4 target[]; };
layout(binding = 3, rgba32f) uniform readonly image2D gb_position_depth;
layout(binding = 4, rgba32f) uniform readonly image2D gb_normal_roughness;
layout(binding = 5, rgba32f) uniform writeonly image2D irradiance;

layout(push_constant) uniform Push {
    ScreenCamera camera;
    uint mode;
    float inv_scale;
    float radius;
} pc;

const ivec2 OFFSETS[4] = ivec2[4](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1));

bool same_surface(ivec2 a, ivec2 b, ivec2 size) {
    if (any(lessThan(b, ivec2(0))) || any(greaterThanEqual(b, size))) return false;
    vec4 pa = imageLoad(gb_position_depth, a), pb = imageLoad(gb_position_depth, b);
    if (!(pa.w > 0.0 && pb.w > 0.0) || distance(pa.xyz, pb.xyz) > pc.radius) return false;
    return dot(imageLoad(gb_normal_roughness, a).xyz, imageLoad(gb_normal_roughness, b).xyz) > 0.9;
}

// How many ways pixel p splits its flux: itself and its same-surface neighbours.
float shares(ivec2 p, ivec2 size) {
    float n = 1.0;
    for (int k = 0; k < 4; ++k) n += same_surface(p, p + OFFSETS[k], size) ? 1.0 : 0.0;
    return n;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(gb_position_depth);
    if (any(greaterThanEqual(p, size))) return;
    uint i = uint(p.y * size.x + p.x);
    if (pc.mode == 0u) {
        target[i] = vec4(flux_fixed[3u * i], flux_fixed[3u * i + 1u], flux_fixed[3u * i + 2u], 0.0) * pc.inv_scale;
        return;
    }
    if (pc.mode == 2u) {
        vec4 pd = imageLoad(gb_position_depth, p);
        vec3 e = vec3(0.0);
        if (pd.w > 0.0) {
            vec3 n = imageLoad(gb_normal_roughness, p).xyz;
            e = source[i].rgb / pixel_area(pc.camera, pd.xyz, n, size.y);
        }
        imageStore(irradiance, p, vec4(e, 1.0));
        return;
    }
    vec3 sum = source[i].rgb / shares(p, size);
    for (int k = 0; k < 4; ++k) {
        ivec2 q = p + OFFSETS[k];
        if (same_surface(p, q, size)) sum += source[uint(q.y * size.x + q.x)].rgb / shares(q, size);
    }
    target[i] = vec4(sum, 0.0);
}
