#version 460
#extension GL_GOOGLE_include_directive : require
// A batch of rays through a photon tracer of tracers.glsl (one module per tracer, build.rs): each ray's
// first hit, as the photons would find it, and the impostor texels it fetched. For hard cases and for
// measuring tracers on given rays.
#define BVH_NODES_BINDING 5
#define BVH_TRIANGLES_BINDING 6
#define BVH_ALPHA_BINDING 31
#define TEXTURES_SRGB_BINDING 9
#define TEXTURES_LINEAR_BINDING 10
#include "scene.glsl"
#include "bvh.glsl"
#include "textures.glsl"
#include "scene_hits.glsl"
#define IMPOSTOR_BINDING 12
#define IMPOSTOR_PYRAMID_BINDING 33
#include "impostors.glsl"
#include "tracers.glsl"

layout(local_size_x = 64) in;

struct Ray {
    vec3 origin;
    float t_max;
    vec3 dir;
    float pad;
};

layout(std430, binding = 7) readonly buffer Rays { Ray rays[]; };
layout(std430, binding = 8) writeonly buffer Hits { RayHit hits[]; };
layout(std430, binding = 11) writeonly buffer Fetches { uint fetches[]; };

layout(push_constant) uniform Push {
    uint count;
    float scene_radius;
    float epsilon;
} pc;

void main() {
    uint i = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x + gl_GlobalInvocationID.x;
    if (i >= pc.count) return;
    trace_scene_radius = pc.scene_radius;
    Ray ray = rays[i];
    RayHit hit;
    trace_segment(ray.origin, normalize(ray.dir), pc.epsilon, hit);
    hits[i] = hit;
    fetches[i] = impostor_fetches;
}
