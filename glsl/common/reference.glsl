// What the reference's two passes (pathtrace.comp, lighttrace.comp) share: the push constants
// (src/passes/pathtrace.rs Push), the pinhole camera both ways (a jittered ray through a pixel for path tracing,
// the pixel a point projects to and the camera's importance there for light tracing), Russian roulette.
#ifndef REFERENCE_GLSL
#define REFERENCE_GLSL

layout(push_constant) uniform Push {
    vec4 eye_epsilon;       // camera position; w: ray offset against self-intersection (scene-scaled)
    vec4 forward_tan;       // view direction; w: tan(yfov / 2)
    vec4 up_aspect;         // camera up; w: width / height
    uvec4 size_sample;      // width, height, sample index (one pass of both integrators), light paths per pass
    uvec4 counts;           // light count, emitter count, max path segments, seed
    vec4 bounds;            // the scene's bounding sphere: centre, radius (directional lights' photons)
    float emitter_total;    // sum over emitters of area x luminance(emission): normalises their choice
} pc;

vec3 camera_right() { return cross(pc.forward_tan.xyz, pc.up_aspect.xyz); }

// The unit direction through film point `film` in [0, 1)^2 (x right, y down).
vec3 camera_ray(vec2 film) {
    float t = pc.forward_tan.w;
    return normalize(pc.forward_tan.xyz + (2.0 * film.x - 1.0) * t * pc.up_aspect.w * camera_right()
                     + (1.0 - 2.0 * film.y) * t * pc.up_aspect.xyz);
}

// The pixel that sees point p, and the importance of a box-filtered pixel of the pinhole camera toward p per unit
// of radiance leaving p's area: 1 / (pixel area on the plane at distance 1 x cos^3 theta x distance^2), theta
// the angle off the view axis. False when p is behind the camera or off the image.
bool camera_project(vec3 p, out uint pixel, out float importance) {
    vec3 d = p - pc.eye_epsilon.xyz;
    float z = dot(d, pc.forward_tan.xyz);
    pixel = 0u;
    importance = 0.0;
    if (z <= 0.0) return false;
    float t = pc.forward_tan.w, aspect = pc.up_aspect.w;
    vec2 film = vec2(0.5 + 0.5 * dot(d, camera_right()) / (z * t * aspect), 0.5 - 0.5 * dot(d, pc.up_aspect.xyz) / (z * t));
    if (any(lessThan(film, vec2(0.0))) || any(greaterThanEqual(film, vec2(1.0)))) return false;
    uvec2 size = pc.size_sample.xy;
    uvec2 xy = min(uvec2(film * vec2(size)), size - 1u);
    pixel = xy.y * size.x + xy.x;
    float dist2 = dot(d, d);
    float cos_theta = z * inversesqrt(dist2);
    float pixel_area = 4.0 * t * t * aspect / float(size.x * size.y);
    importance = 1.0 / (pixel_area * cos_theta * cos_theta * cos_theta * dist2);
    return true;
}

// Russian roulette after RR_START path vertices: survive with the throughput's largest channel (clamped), reweighed.
const uint RR_START = 3u;
// Include random.glsl first.
bool russian_roulette(uint vertex, inout Rng rng, inout vec3 throughput) {
    if (vertex + 1u < RR_START) return true;
    float q = clamp(max(throughput.r, max(throughput.g, throughput.b)), 0.05, 0.95);
    throughput /= q;
    return rng_next(rng) < q;
}

#endif
