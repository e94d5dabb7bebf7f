#version 460
// The splatting baseline's kernel: at the surface the pixel sees (G-buffer position and normal), a photon of
// flux Phi within world distance d < r adds irradiance Phi K(d), K(d) = 2 / (pi r^2) (1 - d^2 / r^2) (the 2D
// Epanechnikov kernel, integral 1 over the disc), if the surface faces the way the photon's does and passes
// within a tenth of r of its plane. Additive blending sums every photon over the pixel.
layout(binding = 1, rgba32f) uniform readonly image2D gb_position_depth;
layout(binding = 2, rgba32f) uniform readonly image2D gb_normal_roughness;

layout(push_constant) uniform Push {
    mat4 view_projection;
    vec4 eye_radius;
} pc;

layout(location = 0) flat in vec3 photon_position;
layout(location = 1) flat in vec3 photon_normal;
layout(location = 2) flat in vec4 photon_flux_kind;

layout(location = 0) out vec4 indirect;  // irradiance (W/m2) of arrivals after a diffuse or glossy event
layout(location = 1) out vec4 caustic;   // of caustic arrivals (only delta events since the light)

const float PI = 3.14159265358979;

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec4 pd = imageLoad(gb_position_depth, pixel);
    vec3 n = imageLoad(gb_normal_roughness, pixel).xyz;
    float r = pc.eye_radius.w;
    vec3 offset = pd.xyz - photon_position;
    float d2 = dot(offset, offset);
    if (!(pd.w > 0.0) || d2 >= r * r || dot(n, photon_normal) < 0.7 || abs(dot(offset, photon_normal)) > 0.1 * r) {
        discard;
    }
    vec4 e = vec4(photon_flux_kind.rgb * (2.0 / (PI * r * r) * (1.0 - d2 / (r * r))), 0.0);
    bool is_caustic = photon_flux_kind.w > 0.5;
    indirect = is_caustic ? vec4(0.0) : e;
    caustic = is_caustic ? e : vec4(0.0);
}
