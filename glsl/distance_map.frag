#version 460
// Radial distance |p - c| (cube) or distance along the light from the map's entry plane (ortho), and the
// surface seen: unit shading normal turned toward the probe (or against the light), material index.
layout(location = 0) in vec3 from_centre;
layout(location = 1) in vec3 surface_normal;
layout(location = 2) flat in uint surface_material;
layout(location = 0) out float distance;
layout(location = 1) out vec4 normal_material;

layout(push_constant) uniform Push {
    vec4 centre_near;
    vec4 dir_half;
    float far_plane;
    uint ortho;
    uint face;
} pc;

void main() {
    distance = pc.ortho == 0u ? length(from_centre) : dot(from_centre, pc.dir_half.xyz) + pc.dir_half.w;
    vec3 toward = pc.ortho == 0u ? -from_centre : -pc.dir_half.xyz;
    vec3 n = normalize(surface_normal);
    normal_material = vec4(dot(n, toward) < 0.0 ? -n : n, float(surface_material));
}
