#version 460
#extension GL_GOOGLE_include_directive : require
// Direct light: emission seen by the camera, every punctual light shadowed by a BVH ray or its distance map, and
// the emissive surfaces (direct_light.glsl: their triangles' exact irradiance times the share of it that shadow
// rays to random points of them find unblocked), the environment's (direct_light.glsl), and where nothing is hit the
// environment as background.
#define BVH_NODES_BINDING 5
#define BVH_TRIANGLES_BINDING 6
#define BVH_ALPHA_BINDING 31
#define TEXTURES_SRGB_BINDING 9
#define TEXTURES_LINEAR_BINDING 10
#include "scene.glsl"
#include "brdf.glsl"
#include "bvh.glsl"
#include "textures.glsl"
#include "scene_hits.glsl"
#include "lights.glsl"
#include "distance_map.glsl"
#include "emitter_lights.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

// The scene at SceneGpu::bind's bindings (scene_hits.glsl, bvh.glsl, textures.glsl); the pass's own from 8 on.
layout(std430, binding = 8) readonly buffer EmitterLights { EmitterLight emitter_lights[]; };
layout(binding = 11, rgba32f) uniform writeonly image2D out_direct;
layout(binding = 17) uniform sampler2DArray cube_maps;
layout(binding = 18) uniform sampler2DArray ortho_maps;
layout(binding = 19, rgba32f) uniform readonly image2D gb_position_depth;
layout(binding = 20, rgba32f) uniform readonly image2D gb_normal_roughness;
layout(binding = 21, rgba32f) uniform readonly image2D gb_base_metallic;
layout(binding = 22, rgba32f) uniform readonly image2D gb_emission_material;
layout(std430, binding = 24) readonly buffer EmitterTriangles { EmitterTriangle emitter_triangles[]; };

#define REFINED_LIST_BINDING 23
#include "refined_pixels.glsl"

layout(push_constant) uniform Push {
    vec4 eye;            // w: ray offset off surfaces (scene radius x 1e-5)
    // The camera's view direction, and its right and up vectors scaled to the image plane at distance 1; w of the
    // first two: this sample's shift in pixels (each pixel sampled at its centre minus it, as the G-buffer).
    vec4 forward_jitter_x;
    vec4 right_jitter_y;
    vec4 up;
    uvec4 emitters;      // direct_light's `emitters` (src/scene/gpu.rs emitter_sampling)
    uint light_count;
    uint sample_index;   // this sub-pixel sample (from the second on, only the pixels composite.comp refines)
    uint shadow_rays;    // 1: punctual lights' shadows from BVH rays, 0: from their distance maps
    uint batches;        // direct_light's `batches` (src/passes/mod.rs SubPixelSample)
} pc;

#include "direct_light.glsl"

void main() {
    ivec2 pixel;
    if (!screen_pixel(pc.sample_index, imageSize(out_direct), pixel)) return;
    vec4 pd = imageLoad(gb_position_depth, pixel);
    vec4 em = imageLoad(gb_emission_material, pixel);
    if (pd.w <= 0.0) {
        // Nothing there: the environment, where the camera sees it.
        vec3 background = vec3(0.0);
        if (env_background()) {
            vec2 film = (vec2(pixel) + 0.5 - vec2(pc.forward_jitter_x.w, pc.right_jitter_y.w)) / vec2(imageSize(out_direct));
            vec3 d = pc.forward_jitter_x.xyz + (2.0 * film.x - 1.0) * pc.right_jitter_y.xyz + (1.0 - 2.0 * film.y) * pc.up.xyz;
            background = env_radiance_smooth(normalize(d));
        }
        imageStore(out_direct, pixel, vec4(background, 0.0));
        return;
    }
    vec4 nr = imageLoad(gb_normal_roughness, pixel);
    vec4 bm = imageLoad(gb_base_metallic, pixel);
    Material m = materials[uint(em.w + 0.5)];
    Surface s = Surface(bm.rgb, bm.a, nr.a, m.params.z, m.params.w, m.specular_color.rgb, m.emission_transmission.a);
    vec3 p = pd.xyz;
    vec3 n = nr.xyz;
    vec3 v = normalize(pc.eye.xyz - p);
    float noise;
    Rng rng = rng_seed(uint(pixel.x), uint(pixel.y), pc.sample_index);
    vec3 radiance = em.rgb + direct_light(s, p, n, v, pc.light_count, pc.emitters, pc.eye.w,
                                           pc.shadow_rays != 0u, pc.batches, rng, noise);
    // w: the luminance of the shadow rays' noise in it (composite.comp: no reason to refine the pixel).
    imageStore(out_direct, pixel, vec4(radiance, noise));
}
