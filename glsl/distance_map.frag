#version 460
#extension GL_GOOGLE_include_directive : require
// Radial distance |p - c| (cube) or distance along the light from the map's entry plane (ortho), and the
// surface seen: its unit shading normal as authored (front side), and the index of the triangle (exact in a
// float below 2^24 triangles), from which tracers get position, normals, uv and material of a hit. MASK and BLEND
// surfaces are left out where they are not there, as every ray pass leaves them out.
#define TEXTURES_SRGB_BINDING 1
#define TEXTURES_LINEAR_BINDING 2
#include "textures.glsl"

// The pipeline of scenes with MASK or BLEND materials (the others keep the depth test before shading).
layout(constant_id = 0) const bool ALPHA_TESTED = false;

layout(location = 0) in vec3 from_centre;
layout(location = 1) in vec3 surface_normal;
layout(location = 2) in vec2 tex_uv;
layout(location = 3) flat in uint surface_material;
layout(location = 4) in float vertex_alpha;
layout(location = 5) in vec2 tex_uv1;
layout(location = 0) out float distance;
layout(location = 1) out vec4 normal_triangle;

layout(std430, binding = 0) readonly buffer Materials { Material materials[]; };

layout(push_constant) uniform Push {
    vec4 centre_near;
    vec4 dir_half;
    float far_plane;
    uint ortho;
    uint face;
    uint first_triangle;   // the scene triangle of the draw's first (gl_PrimitiveID restarts in every draw)
} pc;

// A number in [0, 1) per texel, face and triangle: the BLEND surface covers a fraction alpha of the texels.
float texel_number(uvec2 p, uint triangle) {
    uint h = (p.x * 0x8da6b343u) ^ (p.y * 0xd8163841u) ^ ((triangle + pc.face) * 0xcb1ab31fu);
    h = (h ^ (h >> 16u)) * 0x45d9f3bu;
    h ^= h >> 16u;
    return float(h >> 8u) / 16777216.0;
}

void main() {
    uint triangle = pc.first_triangle + uint(gl_PrimitiveID);
    if (ALPHA_TESTED) {
        Material m = materials[surface_material];
        float alpha = m.base_color.a * vertex_alpha * material_texture(m, 0u, tex_uv, tex_uv1).a;
        if (!alpha_covers(m, alpha, texel_number(uvec2(gl_FragCoord.xy), triangle))) discard;
    }
    distance = pc.ortho == 0u ? length(from_centre) : dot(from_centre, pc.dir_half.xyz) + pc.dir_half.w;
    normal_triangle = vec4(normalize(surface_normal), float(triangle));
}
