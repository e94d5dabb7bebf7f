#version 460
// Radial distance |p - c| (cube) or distance along the light from the map's entry plane (ortho), and the
// surface seen: its unit shading normal as authored (front side), and the index of the triangle (exact in a
// float below 2^24 triangles), from which tracers get position, normals, uv and material of a hit.
layout(location = 0) in vec3 from_centre;
layout(location = 1) in vec3 surface_normal;
layout(location = 0) out float distance;
layout(location = 1) out vec4 normal_triangle;

layout(push_constant) uniform Push {
    vec4 centre_near;
    vec4 dir_half;
    float far_plane;
    uint ortho;
    uint face;
} pc;

void main() {
    distance = pc.ortho == 0u ? length(from_centre) : dot(from_centre, pc.dir_half.xyz) + pc.dir_half.w;
    // One draw covers the whole index buffer, so the primitive index is the scene's triangle index.
    normal_triangle = vec4(normalize(surface_normal), float(gl_PrimitiveID));
}
