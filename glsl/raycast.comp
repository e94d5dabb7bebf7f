#version 460
#extension GL_GOOGLE_include_directive : require
// A batch of rays against the scene BVH: the closest hit of each, or (any_hit) whether anything is hit.
#define BVH_NODES_BINDING 0
#define BVH_TRIANGLES_BINDING 1
// Geometry alone: probe placement and the tracers' accuracy need where surfaces are, whatever their alpha.
#define BVH_OPAQUE
#include "bvh.glsl"

layout(local_size_x = 64) in;

struct Ray {
    vec3 origin;
    float t_max;
    vec3 dir;
    float pad;
};

layout(std430, binding = 2) readonly buffer Rays { Ray rays[]; };
layout(std430, binding = 3) writeonly buffer Hits { RayHit hits[]; };

layout(push_constant) uniform Push {
    uint count;
    uint any_hit;
} pc;

void main() {
    // Rows of groups let a batch exceed the device's group count limit in x.
    uint i = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x + gl_GlobalInvocationID.x;
    if (i >= pc.count) return;
    Ray ray = rays[i];
    RayHit hit;
    if (pc.any_hit != 0u) {
        // Occlusion only: triangle 0 stands for "something is hit".
        bool occluded = trace_any(ray.origin, ray.dir, ray.t_max);
        hit = RayHit(0.0, 0.0, 0.0, occluded ? 0u : BVH_MISS);
    } else {
        trace_closest(ray.origin, ray.dir, ray.t_max, hit);
    }
    hits[i] = hit;
}
