#version 460
#extension GL_GOOGLE_include_directive : require
// Renders scene triangles into a distance map: cube face `face` around `centre`, or (ortho = 1) an
// orthographic view along a directional light. Besides the distance, each texel keeps the surface's normal and
// triangle: what a photon tracer needs at an impostor hit.
#include "distance_map.glsl"

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
// For MASK and BLEND materials' alpha: both uv sets, the material, COLOR_0.
layout(location = 2) in vec2 uv;
layout(location = 3) in uint material;
layout(location = 4) in vec4 color;
layout(location = 5) in vec2 uv1;
layout(location = 0) out vec3 from_centre;
layout(location = 1) out vec3 surface_normal;
layout(location = 2) out vec2 tex_uv;
layout(location = 3) flat out uint surface_material;
layout(location = 4) out float vertex_alpha;
layout(location = 5) out vec2 tex_uv1;

layout(push_constant) uniform Push {
    vec4 centre_near;   // xyz: cube centre or ortho map centre; w: near plane (cube)
    vec4 dir_half;      // ortho: direction the light travels, half size of the map square
    float far_plane;
    uint ortho;
    uint face;
} pc;

void main() {
    vec3 d = position - pc.centre_near.xyz;
    from_centre = d;
    surface_normal = normal;
    tex_uv = uv;
    surface_material = material;
    vertex_alpha = color.a;
    tex_uv1 = uv1;
    if (pc.ortho == 0u) {
        vec3 f = cube_face_coords(pc.face, d);
        float n = pc.centre_near.w, fa = pc.far_plane;
        // Perspective depth of the face's major axis; clip w = ma gives u, v of the face table.
        gl_Position = vec4(f.x, f.y, f.z * fa / (fa - n) - fa * n / (fa - n), f.z);
    } else {
        vec3 u, v;
        ortho_basis(pc.dir_half.xyz, u, v);
        float h = pc.dir_half.w;
        gl_Position = vec4(dot(d, u) / h, dot(d, v) / h, (dot(d, pc.dir_half.xyz) + h) / (2.0 * h), 1.0);
    }
}
