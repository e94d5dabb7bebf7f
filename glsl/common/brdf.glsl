// The glTF metallic-roughness BRDF, in the form the reference renders use (tests/data/reference/README.md):
// dielectric = (1 - F0) Lambert(base) (1 - transmission) + GGX with the exact dielectric Fresnel of the IOR,
// metal = GGX with Schlick Fresnel from F0 = base colour; GGX alpha = roughness^2, separable Smith shadowing.
#ifndef BRDF_GLSL
#define BRDF_GLSL

const float PI = 3.14159265358979;
// Below this alpha a lobe is a perfect mirror: a delta that punctual lights cannot hit.
const float MIN_ALPHA = 1e-3;

// Rec.709 luminance (src/scene/emitters.rs `luminance`).
float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }

// Unpolarised Fresnel reflectance of a dielectric interface with relative IOR `eta`, for cos(incident) c.
float fresnel_dielectric(float c, float eta) {
    c = clamp(c, 0.0, 1.0);
    float g2 = eta * eta - 1.0 + c * c;
    if (g2 < 0.0) return 1.0;  // total internal reflection
    float g = sqrt(g2);
    float a = (g - c) / (g + c);
    float b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    return 0.5 * a * a * (1.0 + b * b);
}

vec3 fresnel_schlick(vec3 f0, float c) {
    float m = pow(1.0 - clamp(c, 0.0, 1.0), 5.0);
    return f0 + (1.0 - f0) * m;
}

float ggx_d(float nh, float alpha) {
    float a2 = alpha * alpha;
    float t = nh * nh * (a2 - 1.0) + 1.0;
    return a2 / (PI * t * t);
}

// Smith shadowing of one direction for GGX.
float ggx_g1(float nx, float alpha) {
    float a2 = alpha * alpha;
    return 2.0 * nx / (nx + sqrt(a2 + (1.0 - a2) * nx * nx));
}

struct Surface {
    vec3 base;
    float metallic;
    float roughness;
    float ior;
    float specular;
    vec3 specular_color;
    float transmission;
};

// The dielectric's Lambertian reflectance: (1 - F0) (1 - transmission) base.
vec3 lambert_albedo(Surface s) {
    float f0_dielectric = (s.ior - 1.0) / (s.ior + 1.0);
    f0_dielectric *= f0_dielectric * s.specular;
    return (1.0 - f0_dielectric) * (1.0 - s.transmission) * s.base;
}

// The whole surface's Lambertian reflectance (metals have none): what the light gathering volume treats as
// diffuse, on both the sending and the receiving side.
vec3 diffuse_albedo(Surface s) { return (1.0 - s.metallic) * lambert_albedo(s); }

// The dielectric's share of light reflected at cos(theta_v) nv: KHR_materials_specular's factor times Fresnel's,
// but all of it beyond the critical angle, where there is no refraction for the rest to go to (lost light
// otherwise: glass with a factor below 1 darkened at every internal reflection).
float dielectric_reflectance(Surface s, float nv) {
    float f = fresnel_dielectric(nv, s.ior);
    return f < 1.0 ? s.specular * f : 1.0;
}

// Fresnel reflectance of a smooth surface's mirror lobe seen at cos(theta_v) nv.
vec3 specular_reflectance(Surface s, float nv) {
    float fd = dielectric_reflectance(s, nv);
    return s.metallic * fresnel_schlick(s.base, nv) + (1.0 - s.metallic) * fd * s.specular_color;
}

// The rough specular lobe's directional albedo, tabulated by cos(theta_v) and roughness (src/brdf_albedo.rs,
// computed by build.rs, uploaded by SceneGpu): channels 0 and 1 the metal's Schlick terms, 2 on a dielectric's
// by r = (ior - 1) / (ior + 1); the albedo, then (from channel ALBEDO_CHANNELS on) the lobe's first moments along
// the normal and along the tangent towards the mirror direction. Bound at BRDF_ALBEDO_BINDING by every pass that
// reads it.
#include "brdf_albedo_table.glsl"
#define BRDF_ALBEDO_BINDING 32
layout(std430, binding = BRDF_ALBEDO_BINDING) readonly buffer BrdfAlbedo {
    float ALBEDO_TABLE[];
};

// Channel `c` of the table at cos(theta_v) nv and roughness, bilinear (src/brdf_albedo.rs `lookup`).
float albedo_table(int c, float nv, float roughness) {
    float x = clamp(nv, 0.0, 1.0) * float(ALBEDO_NV - 1);
    float y = clamp(roughness, 0.0, 1.0) * float(ALBEDO_ROUGHNESS - 1);
    int i = min(int(x), ALBEDO_NV - 2);
    int j = min(int(y), ALBEDO_ROUGHNESS - 2);
    float fx = x - float(i), fy = y - float(j);
    int at = (c * ALBEDO_ROUGHNESS + j) * ALBEDO_NV + i;
    float low = mix(ALBEDO_TABLE[at], ALBEDO_TABLE[at + 1], fx);
    float high = mix(ALBEDO_TABLE[at + ALBEDO_NV], ALBEDO_TABLE[at + ALBEDO_NV + 1], fx);
    return mix(low, high, fy);
}

// Directional albedo (moment 0) or first moment along n (1) or the mirror tangent (2) of the rough specular lobe
// seen at cos(theta_v) nv, shadowing and masking in: our BRDF integrated (src/brdf_albedo.rs), F0 A + B for
// metals (Schlick's Fresnel), for dielectrics the exact Fresnel of the IOR interpolated between the table's IORs
// in r^2 (src/brdf_albedo.rs `dielectric`) and scaled by the specular factor and colour (KHR_materials_specular
// scales the whole Fresnel term, as brdf_cos does).
vec3 rough_specular_moment(Surface s, float nv, int moment) {
    int c = moment * ALBEDO_CHANNELS;
    vec3 metal = s.base * albedo_table(c, nv, s.roughness) + albedo_table(c + 1, nv, s.roughness);
    float r_max = float(ALBEDO_R_COUNT - 1) * ALBEDO_R_STEP;
    float r = clamp((s.ior - 1.0) / (s.ior + 1.0), 0.0, r_max);
    int k = min(int(r / ALBEDO_R_STEP), ALBEDO_R_COUNT - 2);
    float r0 = float(k) * ALBEDO_R_STEP, r1 = r0 + ALBEDO_R_STEP;
    float t = (r * r - r0 * r0) / (r1 * r1 - r0 * r0);
    float fresnel = mix(albedo_table(c + 2 + k, nv, s.roughness), albedo_table(c + 3 + k, nv, s.roughness), t);
    vec3 dielectric = s.specular * s.specular_color * fresnel;
    return mix(dielectric, metal, s.metallic);
}

vec3 rough_specular_albedo(Surface s, float nv) { return rough_specular_moment(s, nv, 0); }

// What photon gatherers treat as Lambertian at a surface seen (or lit) at cos(theta) nv: the diffuse albedo and,
// unless the surface is a mirror, its rough specular lobe's directional albedo.
vec3 gathered_albedo(Surface s, float nv) {
    bool mirror = s.roughness * s.roughness < MIN_ALPHA;
    return diffuse_albedo(s) + (mirror ? vec3(0.0) : rough_specular_albedo(s, nv));
}

// BRDF times cos(theta_l) for unit normal n, view v and light l (all pointing away from the surface).
vec3 brdf_cos(Surface s, vec3 n, vec3 v, vec3 l) {
    float nl = dot(n, l);
    float nv = dot(n, v);
    if (nl <= 0.0 || nv <= 0.0) return vec3(0.0);
    vec3 diffuse = lambert_albedo(s) / PI;
    float alpha = s.roughness * s.roughness;
    vec3 dielectric = diffuse;
    vec3 metal = vec3(0.0);
    if (alpha >= MIN_ALPHA) {
        vec3 h = normalize(v + l);
        float vh = dot(v, h);
        float micro = ggx_d(max(dot(n, h), 0.0), alpha) * ggx_g1(nl, alpha) * ggx_g1(nv, alpha) / (4.0 * nl * nv);
        dielectric += s.specular * s.specular_color * fresnel_dielectric(vh, s.ior) * micro;
        metal = fresnel_schlick(s.base, vh) * micro;
    }
    return mix(dielectric, metal, s.metallic) * nl;
}

#endif
