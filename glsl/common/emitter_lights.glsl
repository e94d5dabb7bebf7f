// The emissive surfaces for direct light: virtual point lights on them (src/scene/emitters.rs EmitterLight) and
// the emissive triangles themselves (EmitterTriangle), whose unshadowed irradiance Lambert's formula gives exactly.
#ifndef EMITTER_LIGHTS_GLSL
#define EMITTER_LIGHTS_GLSL

// pad: its emitter's scene triangle + 1 where the emitter's light varies over its surface (0: it does not), as uint
// bits; intensity.w: the light's barycentrics on that triangle, packUnorm2x16 bits (direct_light.glsl emitter_tint).
struct EmitterLight {
    vec3 position;
    float patch_radius2;
    vec3 normal;
    float pad;
    vec4 intensity;
};

// Corners counter-clockwise seen from the emitting side; a.w: the cumulative share of the emitters' power (area x
// luminance) up to and including this triangle; rgb: emitted radiance; radiance.w: as EmitterLight.pad.
struct EmitterTriangle {
    vec4 a;
    vec4 b;
    vec4 c;
    vec4 radiance;
};

// Irradiance at p (unit normal n) from a Lambertian triangle of radiance 1 emitting from its front face, with
// nothing in between: Lambert's formula E = 1/2 sum_k theta_k <n, normalize(u_k x u_k+1)> over the edges of the
// triangle clipped to p's horizon (u_k: unit directions to its corners, theta_k: the angle between them).
// `centre`: the mean of the clipped corners (a point of the triangle that p sees).
float triangle_irradiance(vec3 a, vec3 b, vec3 c, vec3 p, vec3 n, out vec3 centre) {
    centre = p;
    vec3 area_normal = 0.5 * cross(b - a, c - a);
    if (dot(p - a, area_normal) <= 0.0) return 0.0;  // behind the emitting face
    // Seen under less than about 1e-3 rad, the edges' terms cancel to round-off: a point source is exact enough.
    vec3 to_centroid = (a + b + c) / 3.0 - p;
    float d2 = dot(to_centroid, to_centroid);
    if (max(max(dot(b - a, b - a), dot(c - b, c - b)), dot(a - c, a - c)) < 1e-6 * d2) {
        centre = p + to_centroid;
        return max(dot(n, to_centroid), 0.0) * max(dot(area_normal, -to_centroid), 0.0) / (d2 * d2);
    }
    vec3 corners[3] = vec3[3](a - p, b - p, c - p);
    vec3 clipped[4];
    int count = 0;
    for (int k = 0; k < 3; ++k) {
        vec3 q0 = corners[k], q1 = corners[(k + 1) % 3];
        float h0 = dot(q0, n), h1 = dot(q1, n);
        if (h0 > 0.0) clipped[count++] = q0;
        if ((h0 > 0.0) != (h1 > 0.0) && count < 4) clipped[count++] = q0 + (q1 - q0) * (h0 / (h0 - h1));
    }
    if (count < 3) return 0.0;
    float sum = 0.0;
    vec3 mean = vec3(0.0);
    for (int k = 0; k < count; ++k) {
        mean += clipped[k];
        vec3 u0 = normalize(clipped[k]), u1 = normalize(clipped[(k + 1) % count]);
        vec3 w = cross(u0, u1);
        float s = length(w);
        // theta / sin(theta) -> 1 for corners seen in one direction.
        if (s > 1e-12) sum += atan(s, dot(u0, u1)) / s * dot(n, w);
    }
    centre = p + mean / float(count);
    return 0.5 * abs(sum);
}

#endif
