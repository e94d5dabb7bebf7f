#version 460
#extension GL_GOOGLE_include_directive : require
// A batch of rays against the scene BVH: the closest hit of each, or (any_hit) whether anything is hit.
// The scene's bindings (src/scene/gpu.rs SceneGpu::bind). Alpha as every pass reads it: MASK and BLEND
// surfaces let rays through where they are not there, as they do the photons (so the tracers' accuracy is
// measured against what the exact tracer does) and the probes' impostors (so placement sees what a probe
// will).
#define BVH_NODES_BINDING 5
#define BVH_TRIANGLES_BINDING 6
#define BVH_ALPHA_BINDING 31
#define TEXTURES_SRGB_BINDING 9
#define TEXTURES_LINEAR_BINDING 10
#include "bvh.glsl"

layout(local_size_x = 64) in;

struct Ray {
    vec3 origin;
    float t_max;
    vec3 dir;
    float pad;
};

layout(std430, binding = 7) readonly buffer Rays { Ray rays[]; };
layout(std430, binding = 8) writeonly buffer Hits { RayHit hits[]; };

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
