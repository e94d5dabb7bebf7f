// Sampling of the BSDF of brdf.glsl for path tracing. Lobe probabilities follow their expected weights:
// metal (metallic), dielectric reflection (specular x Fresnel at the view angle), transmission (the rest x
// transmission factor) and diffuse. Rough reflection lobes are GGX (sampled from D(h) n.h); smooth ones
// (alpha < MIN_ALPHA) are delta mirrors; transmission is always a smooth dielectric (refraction through a
// KHR_materials_volume solid, straight through a thin wall), tinted by the base colour as glTF specifies.
#ifndef BSDF_GLSL
#define BSDF_GLSL
#include "brdf.glsl"

struct LobeProbabilities { float diffuse; float reflect; float transmit; };

LobeProbabilities lobe_probabilities(Surface s, float nv) {
    float fd = dielectric_reflectance(s, nv);
    float d = 1.0 - s.metallic;
    return LobeProbabilities(d * (1.0 - fd) * (1.0 - s.transmission), s.metallic + d * fd, d * (1.0 - fd) * s.transmission);
}

bool is_smooth(Surface s) { return s.roughness * s.roughness < MIN_ALPHA; }

// An orthonormal basis (t, b) perpendicular to unit n.
void basis(vec3 n, out vec3 t, out vec3 b) {
    t = normalize(abs(n.x) > 0.5 ? cross(n, vec3(0.0, 1.0, 0.0)) : cross(n, vec3(1.0, 0.0, 0.0)));
    b = cross(n, t);
}

// A direction around n with density cos(theta) / pi.
vec3 sample_cosine(vec3 n, float u1, float u2) {
    float r = sqrt(u1), phi = 2.0 * PI * u2;
    vec3 t, b;
    basis(n, t, b);
    return normalize(r * cos(phi) * t + r * sin(phi) * b + sqrt(max(0.0, 1.0 - u1)) * n);
}

// A GGX half vector around n with density D(h) n.h.
vec3 sample_ggx_half(vec3 n, float alpha, float u1, float u2) {
    float tan2 = alpha * alpha * u1 / max(1.0 - u1, 1e-7);
    float cos_t = inversesqrt(1.0 + tan2), sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
    float phi = 2.0 * PI * u2;
    vec3 t, b;
    basis(n, t, b);
    return normalize(sin_t * cos(phi) * t + sin_t * sin(phi) * b + cos_t * n);
}

// Density (solid angle) of sampling l from v by the non-delta lobes: what MIS weighs emitter samples against.
float bsdf_pdf(Surface s, vec3 n, vec3 v, vec3 l) {
    float nl = dot(n, l), nv = dot(n, v);
    if (nl <= 0.0 || nv <= 0.0) return 0.0;
    LobeProbabilities p = lobe_probabilities(s, nv);
    float pdf = p.diffuse * nl / PI;
    if (!is_smooth(s)) {
        vec3 h = normalize(v + l);
        float alpha = s.roughness * s.roughness;
        pdf += p.reflect * ggx_d(max(dot(n, h), 0.0), alpha) * max(dot(n, h), 0.0) / (4.0 * max(dot(v, h), 1e-7));
    }
    return pdf;
}

struct BsdfSample {
    vec3 dir;
    vec3 weight;   // f cos / pdf
    float pdf;     // 0 for delta events
    bool valid;
};

// Samples an outgoing direction at a surface seen from v (n faces v); s.ior is the IOR relative to v's side
// (inverted by the caller when leaving a solid). `solid`: refract (KHR_materials_volume), else thin-walled.
BsdfSample sample_bsdf(Surface s, vec3 n, vec3 v, bool solid, float u0, float u1, float u2) {
    float nv = max(dot(n, v), 1e-6);
    LobeProbabilities p = lobe_probabilities(s, nv);
    BsdfSample o = BsdfSample(vec3(0.0), vec3(0.0), 0.0, false);
    if (u0 < p.transmit) {
        vec3 t = solid ? refract(-v, n, 1.0 / s.ior) : -v;
        if (dot(t, t) == 0.0) return o;
        // (1 - F) x transmission was this event's probability share: what is left is the tint.
        o.dir = normalize(t);
        o.weight = s.base;
        o.valid = true;
        return o;
    }
    if (is_smooth(s) && u0 < p.transmit + p.reflect) {
        o.dir = reflect(-v, n);
        o.weight = specular_reflectance(s, nv) / max(p.reflect, 1e-7);
        o.valid = true;
        return o;
    }
    // Non-delta lobes: pick diffuse or GGX by their probabilities, weigh by the combined density (one-sample MIS).
    float rough_reflect = is_smooth(s) ? 0.0 : p.reflect;
    float choose = (u0 - p.transmit - (is_smooth(s) ? p.reflect : 0.0)) / max(p.diffuse + rough_reflect, 1e-7);
    vec3 l;
    if (choose < p.diffuse / max(p.diffuse + rough_reflect, 1e-7)) {
        l = sample_cosine(n, u1, u2);
    } else {
        vec3 h = sample_ggx_half(n, s.roughness * s.roughness, u1, u2);
        l = reflect(-v, h);
    }
    float pdf = bsdf_pdf(s, n, v, l);
    if (pdf <= 0.0) return o;
    o.dir = l;
    o.pdf = pdf;
    o.weight = brdf_cos(s, n, v, l) / pdf;
    o.valid = true;
    return o;
}

#endif
