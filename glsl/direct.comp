#version 460
#extension GL_GOOGLE_include_directive : require
// Direct light: emission seen by the camera, every punctual light shadowed by its distance map, and the
// emissive surfaces as virtual point lights (src/scene/emitters.rs EmitterLight) shadowed by BVH rays.
#define BVH_NODES_BINDING 9
#define BVH_TRIANGLES_BINDING 10
#include "scene.glsl"
#include "brdf.glsl"
#include "lights.glsl"
#include "distance_map.glsl"
#include "bvh.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0, rgba32f) uniform readonly image2D gb_position_depth;
layout(binding = 1, rgba32f) uniform readonly image2D gb_normal_roughness;
layout(binding = 2, rgba32f) uniform readonly image2D gb_base_metallic;
layout(binding = 3, rgba32f) uniform readonly image2D gb_emission_material;
layout(std430, binding = 4) readonly buffer Materials { Material materials[]; };
layout(std430, binding = 5) readonly buffer Lights { Light lights[]; };
layout(binding = 6) uniform sampler2DArray cube_maps;
layout(binding = 7) uniform sampler2DArray ortho_maps;
layout(binding = 8, rgba32f) uniform writeonly image2D out_direct;

struct EmitterLight {
    vec3 position;
    float patch_radius2;
    vec3 normal;
    float pad;
    vec4 intensity;
};
layout(std430, binding = 11) readonly buffer EmitterLights { EmitterLight emitter_lights[]; };

layout(push_constant) uniform Push {
    vec4 eye;            // w: ray offset off surfaces (scene radius x 1e-5)
    uint light_count;
    uint emitter_light_count;
} pc;

// Light from emitter light e arriving at p (normal n) along unit `to_light`, shadowed by a BVH ray: the
// Lambertian patch's intensity toward p over d^2 + patch radius^2 (exact on a disc's axis).
vec3 emitter_incident(EmitterLight e, vec3 p, vec3 n, out vec3 to_light) {
    vec3 d = e.position - p;
    float dist2 = dot(d, d);
    float dist = sqrt(dist2);
    to_light = d / max(dist, 1e-30);
    float facing = dot(e.normal, -to_light);
    if (!(facing > 0.0) || dot(n, to_light) <= 0.0) return vec3(0.0);
    float eps = pc.eye.w;
    if (trace_any(p + n * eps, to_light, dist - 2.0 * eps)) return vec3(0.0);
    return e.intensity.rgb * facing / (dist2 + e.patch_radius2);
}

// Light arriving from `l` at p along unit `to_light`, shadowed by the light's distance map.
vec3 incident(Light l, vec3 p, vec3 n, out vec3 to_light) {
    float dist;
    vec3 e = punctual_incident(l, p, to_light, dist);
    if (all(equal(e, vec3(0.0)))) return e;
    uint map = uint(l.intensity_map.w + 0.5);
    if (light_type(l) == LIGHT_DIRECTIONAL) {
        return e * ortho_visibility(ortho_maps, map, l.direction_range.xyz, l.cone_ortho.xyz, l.cone_ortho.w, p, n);
    }
    return e * cube_visibility(cube_maps, map, l.position_type.xyz, p, n);
}

void main() {
    ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(pixel, imageSize(out_direct)))) return;
    vec4 pd = imageLoad(gb_position_depth, pixel);
    vec4 em = imageLoad(gb_emission_material, pixel);
    if (pd.w <= 0.0) {
        imageStore(out_direct, pixel, vec4(0.0));
        return;
    }
    vec4 nr = imageLoad(gb_normal_roughness, pixel);
    vec4 bm = imageLoad(gb_base_metallic, pixel);
    Material m = materials[uint(em.w + 0.5)];
    Surface s = Surface(bm.rgb, bm.a, nr.a, m.params.z, m.params.w, m.specular_color.rgb, m.emission_transmission.a);
    vec3 p = pd.xyz;
    vec3 n = nr.xyz;
    vec3 v = normalize(pc.eye.xyz - p);
    vec3 radiance = em.rgb;
    for (uint i = 0u; i < pc.light_count; ++i) {
        vec3 l;
        vec3 e = incident(lights[i], p, n, l);
        radiance += e * brdf_cos(s, n, v, l);
    }
    for (uint i = 0u; i < pc.emitter_light_count; ++i) {
        vec3 l;
        vec3 e = emitter_incident(emitter_lights[i], p, n, l);
        radiance += e * brdf_cos(s, n, v, l);
    }
    imageStore(out_direct, pixel, vec4(radiance, 1.0));
}
