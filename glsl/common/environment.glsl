// The environment map (src/scene/environment.rs `gpu_data`): equirectangular radiance in the convention of
// Mitsuba 3's envmap (local direction d -> u = atan2(d.x, -d.z) / 2pi, v = acos(d.y) / pi, row 0 = +Y), turned
// about +Y, with what sampling it needs: texels chosen by luminance x sin(theta), from its brightest texels (the
// "bright" part: a sun, softboxes) or the rest, and the rest's irradiance and GGX-prefiltered radiance maps.
// Bound at ENVIRONMENT_BINDING by every pass that reads it (SceneGpu::bind's set has it); without an environment the
// buffer says so (env_present()).
#ifndef ENVIRONMENT_GLSL
#define ENVIRONMENT_GLSL

#include "brdf.glsl"

#define ENVIRONMENT_BINDING 30
layout(std430, binding = ENVIRONMENT_BINDING) readonly buffer Environment {
    uvec4 env_size;      // width, height, bright texel count, 1 when there is an environment
    vec4 env_rotation;   // cos and sin of the turn about +Y; z: the bright texels' share of the weight; w: total weight
    vec4 env_weights;    // the rest's weight, the bright texels', 1 when the camera sees it, the bright luminance
    uvec4 env_offsets;   // where in env_data: rows' marginal table, bright list, irradiance map, prefiltered maps
    // Texels (rgb radiance, a: the rest's conditional CDF within the row), then the tables above.
    vec4 env_data[];
};

// The irradiance and prefiltered maps' size and the prefiltered maps' roughness steps (level k: (k + 1) / 4).
const uint ENV_MAP_WIDTH = 64u;
const uint ENV_MAP_HEIGHT = 32u;
const uint ENV_PREFILTER_LEVELS = 4u;

bool env_present() { return env_size.w != 0u; }
bool env_background() { return env_present() && env_weights.z > 0.5; }

// World direction <-> the map's frame.
vec3 env_to_local(vec3 d) {
    float c = env_rotation.x, s = env_rotation.y;
    return vec3(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
}
vec3 env_to_world(vec3 d) {
    float c = env_rotation.x, s = env_rotation.y;
    return vec3(c * d.x + s * d.z, d.y, -s * d.x + c * d.z);
}

vec2 env_uv(vec3 local) {
    float u = atan(local.x, -local.z) / (2.0 * PI);
    return vec2(u < 0.0 ? u + 1.0 : u, acos(clamp(local.y, -1.0, 1.0)) / PI);
}

vec3 env_local_direction(vec2 uv) {
    float phi = 2.0 * PI * uv.x, theta = PI * uv.y;
    float s = sin(theta);
    return vec3(s * sin(phi), cos(theta), -s * cos(phi));
}

// The texel of a map of `size` holding uv.
uvec2 env_texel_of(vec2 uv, uvec2 size) {
    return min(uvec2(uv * vec2(size)), size - 1u);
}

// Radiance along world direction d, piecewise constant (what the light estimates integrate and sample).
vec3 env_radiance(vec3 d) {
    if (!env_present()) return vec3(0.0);
    uvec2 t = env_texel_of(env_uv(env_to_local(d)), env_size.xy);
    return env_data[t.y * env_size.x + t.x].rgb;
}

// Bilinear lookup in the map of `size` at env_data[first ...], wrapping in u, clamped in v.
vec3 env_bilinear(uint first, uvec2 size, vec2 uv) {
    vec2 f = uv * vec2(size) - 0.5;
    vec2 base = floor(f);
    vec2 w = f - base;
    int x0 = int(base.x), y0 = int(base.y);
    int width = int(size.x), height = int(size.y);
    uint xa = uint((x0 % width + width) % width), xb = uint(((x0 + 1) % width + width) % width);
    uint ya = uint(clamp(y0, 0, height - 1)), yb = uint(clamp(y0 + 1, 0, height - 1));
    vec3 top = mix(env_data[first + ya * size.x + xa].rgb, env_data[first + ya * size.x + xb].rgb, w.x);
    vec3 bottom = mix(env_data[first + yb * size.x + xa].rgb, env_data[first + yb * size.x + xb].rgb, w.x);
    return mix(top, bottom, w.y);
}

// Radiance along d, bilinear between texels: what the camera and mirrors show.
vec3 env_radiance_smooth(vec3 d) {
    if (!env_present()) return vec3(0.0);
    return env_bilinear(0u, env_size.xy, env_uv(env_to_local(d)));
}

// Solid-angle density of choosing local direction `local` in texel t when texels are chosen with probability
// `texel_probability` and uniformly in (u, v) within.
float env_texel_pdf(float texel_probability, vec3 local) {
    // The same guard at the poles as src/scene/environment.rs.
    float sin_theta = max(length(local.xz), 1e-6);
    float texels = float(env_size.x * env_size.y);
    return texel_probability * texels / (2.0 * PI * PI * sin_theta);
}

// A texel's sampling weight: luminance x sin(theta) at its row's centre.
float env_weight(uvec2 t) {
    float theta = PI * (float(t.y) + 0.5) / float(env_size.y);
    return luminance(env_data[t.y * env_size.x + t.x].rgb) * sin(theta);
}

bool env_is_bright(uvec2 t) {
    return env_size.z > 0u && luminance(env_data[t.y * env_size.x + t.x].rgb) >= env_weights.w;
}

// Whether world direction d sees a bright texel (the part the environment's light samples apart).
bool env_bright_along(vec3 d) {
    return env_is_bright(env_texel_of(env_uv(env_to_local(d)), env_size.xy));
}

// Density of world direction d under the whole map's sampling (texels by weight): for MIS.
float env_pdf(vec3 d) {
    if (!env_present() || env_rotation.w <= 0.0) return 0.0;
    vec3 local = env_to_local(d);
    uvec2 t = env_texel_of(env_uv(local), env_size.xy);
    return env_texel_pdf(env_weight(t) / env_rotation.w, local);
}

// Density of d under the rest's sampling (bright texels excluded).
float env_rest_pdf(vec3 d) {
    if (env_weights.x <= 0.0) return 0.0;
    vec3 local = env_to_local(d);
    uvec2 t = env_texel_of(env_uv(local), env_size.xy);
    if (env_is_bright(t)) return 0.0;
    return env_texel_pdf(env_weight(t) / env_weights.x, local);
}

// Density of d under the bright texels' sampling.
float env_bright_pdf(vec3 d) {
    if (env_weights.y <= 0.0) return 0.0;
    vec3 local = env_to_local(d);
    uvec2 t = env_texel_of(env_uv(local), env_size.xy);
    if (!env_is_bright(t)) return 0.0;
    return env_texel_pdf(env_weight(t) / env_weights.y, local);
}

// A world direction in texel t, uniform in (u, v) within it by `within`.
vec3 env_direction_in(uvec2 t, vec2 within) {
    vec2 uv = (vec2(t) + within) / vec2(env_size.xy);
    return env_to_world(env_local_direction(uv));
}

// The rest's texel for u uniform in [0, 1): a row by the marginal table, a column by the row's conditional CDF;
// `within` the position inside the texel, its x the remainder of the column search.
vec3 env_sample_rest(float u0, float u1, float u2, out float pdf) {
    uint height = env_size.y, width = env_size.x, marginal = env_offsets.x;
    uint lo = 0u, hi = height - 1u;
    while (lo < hi) {
        uint mid = (lo + hi) / 2u;
        if (env_data[marginal + mid].x > u0) hi = mid; else lo = mid + 1u;
    }
    uint row = lo;
    uint first = row * width;
    lo = 0u;
    hi = width - 1u;
    while (lo < hi) {
        uint mid = (lo + hi) / 2u;
        if (env_data[first + mid].a > u1) hi = mid; else lo = mid + 1u;
    }
    uint column = lo;
    float below = column > 0u ? env_data[first + column - 1u].a : 0.0;
    float step = env_data[first + column].a - below;
    float x = step > 0.0 ? clamp((u1 - below) / step, 0.0, 0.999999) : 0.5;
    vec3 d = env_direction_in(uvec2(column, row), vec2(x, u2));
    pdf = env_rest_pdf(d);
    return d;
}

// A bright texel by its weight for u0, uniform within it by (u1, u2).
vec3 env_sample_bright(float u0, float u1, float u2, out float pdf) {
    uint list = env_offsets.y;
    uint lo = 0u, hi = env_size.z - 1u;
    while (lo < hi) {
        uint mid = (lo + hi) / 2u;
        if (env_data[list + mid].y > u0) hi = mid; else lo = mid + 1u;
    }
    uint texel = floatBitsToUint(env_data[list + lo].x);
    vec3 d = env_direction_in(uvec2(texel % env_size.x, texel / env_size.x), vec2(u1, u2));
    pdf = env_bright_pdf(d);
    return d;
}

// A direction by the whole map's weights (the bright part with its share, else the rest), its density env_pdf.
vec3 env_sample(float u0, float u1, float u2, out float pdf) {
    float bright = env_rotation.z;
    vec3 d;
    float part_pdf;
    if (u0 < bright) {
        d = env_sample_bright(u0 / bright, u1, u2, part_pdf);
    } else {
        d = env_sample_rest(min((u0 - bright) / max(1.0 - bright, 1e-7), 0.999999), u1, u2, part_pdf);
    }
    pdf = env_pdf(d);
    return d;
}

// Irradiance from the rest of the map (bright texels excluded) on a surface of world normal n, unshadowed.
vec3 env_rest_irradiance(vec3 n) {
    return env_bilinear(env_offsets.z, uvec2(ENV_MAP_WIDTH, ENV_MAP_HEIGHT), env_uv(env_to_local(n)));
}

// Irradiance from the bright texels alone on a surface of world normal n, unshadowed (after the prefiltered maps).
vec3 env_bright_irradiance(vec3 n) {
    uint first = env_offsets.w + ENV_PREFILTER_LEVELS * ENV_MAP_WIDTH * ENV_MAP_HEIGHT;
    return env_bilinear(first, uvec2(ENV_MAP_WIDTH, ENV_MAP_HEIGHT), env_uv(env_to_local(n)));
}

// The rest's radiance seen along world direction r by a GGX lobe of `roughness` (split-sum prefilter, n = v = r),
// between the prefiltered levels; below the first level's roughness, toward the map itself.
vec3 env_rest_prefiltered(vec3 r, float roughness) {
    vec2 uv = env_uv(env_to_local(r));
    uvec2 size = uvec2(ENV_MAP_WIDTH, ENV_MAP_HEIGHT);
    float level = roughness * float(ENV_PREFILTER_LEVELS) - 1.0;
    if (level < 0.0) {
        uvec2 t = env_texel_of(uv, env_size.xy);
        vec3 sharp = env_is_bright(t) ? vec3(0.0) : env_data[t.y * env_size.x + t.x].rgb;
        return mix(env_bilinear(env_offsets.w, size, uv), sharp, -level);
    }
    uint a = min(uint(level), ENV_PREFILTER_LEVELS - 1u), b = min(a + 1u, ENV_PREFILTER_LEVELS - 1u);
    uint texels = ENV_MAP_WIDTH * ENV_MAP_HEIGHT;
    return mix(env_bilinear(env_offsets.w + a * texels, size, uv), env_bilinear(env_offsets.w + b * texels, size, uv),
               level - float(a));
}

#endif
