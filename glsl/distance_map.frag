#version 460
// Radial distance |p - c| (cube) or distance along the light from the map's entry plane (ortho).
layout(location = 0) in vec3 from_centre;
layout(location = 0) out float distance;

layout(push_constant) uniform Push {
    vec4 centre_near;
    vec4 dir_half;
    float far_plane;
    uint ortho;
    uint face;
} pc;

void main() {
    distance = pc.ortho == 0u ? length(from_centre) : dot(from_centre, pc.dir_half.xyz) + pc.dir_half.w;
}
