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

// Fresnel reflectance of a smooth surface's mirror lobe seen at cos(theta_v) nv.
vec3 specular_reflectance(Surface s, float nv) {
    float fd = s.specular * fresnel_dielectric(nv, s.ior);
    return s.metallic * fresnel_schlick(s.base, nv) + (1.0 - s.metallic) * fd * s.specular_color;
}

// Directional albedo of the rough specular lobe seen at cos(theta_v) nv: F0 A + F90 B with (A, B) Karis' analytic
// fit of the split-sum GGX integral ("Physically Based Shading on Mobile", 2014), shadowing and masking in. F90 is
// 1 for metals and the specular factor and colour for dielectrics (KHR_materials_specular scales the whole
// Fresnel term, as brdf_cos does).
vec3 rough_specular_albedo(Surface s, float nv) {
    vec4 r = s.roughness * vec4(-1.0, -0.0275, -0.572, 0.022) + vec4(1.0, 0.0425, 1.04, -0.04);
    float a004 = min(r.x * r.x, exp2(-9.28 * nv)) * r.x + r.y;
    vec2 ab = vec2(-1.04, 1.04) * a004 + r.zw;
    float f0_dielectric = (s.ior - 1.0) / (s.ior + 1.0);
    f0_dielectric *= f0_dielectric * s.specular;
    vec3 f0 = mix(f0_dielectric * s.specular_color, s.base, s.metallic);
    vec3 f90 = mix(s.specular * s.specular_color, vec3(1.0), s.metallic);
    return max(f0 * ab.x + f90 * ab.y, vec3(0.0));
}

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
