#version 460
#extension GL_GOOGLE_include_directive : require
// Camera G-buffer: world position, shading normal, each texture slot's coordinates, vertex colour (COLOR_0) and
// tangent per fragment, and the draw's normal-map scale.
#include "scene.glsl"
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec4 color;
layout(location = 4) in vec4 tangent;
layout(location = 5) in vec2 uv1;

layout(location = 0) out vec3 world_position;
layout(location = 1) out vec3 world_normal;
layout(location = 2) out vec4 slot_uv01;
layout(location = 3) out vec4 vertex_color;
layout(location = 4) out vec4 vertex_tangent;
layout(location = 5) out vec4 slot_uv23;
layout(location = 6) flat out vec2 normal_map;

layout(std430, binding = 0) readonly buffer Materials { Material materials[]; };

layout(push_constant) uniform Push {
    mat4 view_projection;
    vec4 eye;
    vec4 forward;
    uint material;
} pc;

void main() {
    world_position = position;
    world_normal = normal;
    // The material's texture coordinates are made here, not per fragment: a fragment's helper invocations (the
    // pixels of its 2x2 quad off the triangle, whose values give the texture lookups' derivatives) read zeros from
    // storage buffers on lavapipe, so transforms applied there made the lookups' footprints as wide as the
    // coordinates themselves (the coarsest mip level at every small triangle's edge). Varyings are interpolated
    // there as everywhere. The transform is affine, so transformed per vertex is transformed per fragment.
    Material m = materials[pc.material];
    vec2 slot[4];
    for (uint k = 0u; k < 4u; ++k) slot[k] = transform_uv(m, k, slot_uv(m, k, uv, uv1));
    slot_uv01 = vec4(slot[0], slot[1]);
    slot_uv23 = vec4(slot[2], slot[3]);
    // x: 1 where the material has a normal map; y: its scale (the shading normal's derivatives need them in the
    // helper invocations too).
    normal_map = vec2(m.normal_texture.x >= 0 ? 1.0 : 0.0, intBitsToFloat(m.normal_texture.z));
    vertex_color = color;
    vertex_tangent = tangent;
    gl_Position = pc.view_projection * vec4(position, 1.0);
}
