// Distance maps: cube maps of radial distance |hit - c| around a centre c (one cube = 6 layers in Vulkan
// face order +X -X +Y -Y +Z -Z), and orthographic maps of distance along a directional light.
// The same face table renders the maps and reads them, so texels and lookups agree exactly.
#ifndef DISTANCE_MAP_GLSL
#define DISTANCE_MAP_GLSL

// Face coordinates of direction d seen from a cube centre on `face`: (sc, tc, ma) of the Vulkan cube map
// table; the face image has u = 0.5 (sc / ma + 1), v = 0.5 (tc / ma + 1) with v = 0 the first row. ma > 0 in front.
vec3 cube_face_coords(uint face, vec3 d) {
    switch (face) {
        case 0u: return vec3(-d.z, -d.y, d.x);
        case 1u: return vec3(d.z, -d.y, -d.x);
        case 2u: return vec3(d.x, d.z, d.y);
        case 3u: return vec3(d.x, -d.z, -d.y);
        case 4u: return vec3(d.x, -d.y, d.z);
        default: return vec3(-d.x, -d.y, -d.z);
    }
}

// The unit direction through face coordinates (sc, tc) in [-1, 1] of `face` (inverse of cube_face_coords).
vec3 cube_face_direction(uint face, vec2 st) {
    switch (face) {
        case 0u: return normalize(vec3(1.0, -st.y, -st.x));
        case 1u: return normalize(vec3(-1.0, -st.y, st.x));
        case 2u: return normalize(vec3(st.x, 1.0, st.y));
        case 3u: return normalize(vec3(st.x, -1.0, -st.y));
        case 4u: return normalize(vec3(st.x, -st.y, 1.0));
        default: return normalize(vec3(-st.x, -st.y, -1.0));
    }
}

// The face a direction falls on (major axis; ties to the lower face index).
uint cube_face_of(vec3 d) {
    vec3 a = abs(d);
    if (a.x >= a.y && a.x >= a.z) return d.x >= 0.0 ? 0u : 1u;
    if (a.y >= a.z) return d.y >= 0.0 ? 2u : 3u;
    return d.z >= 0.0 ? 4u : 5u;
}

// An orthonormal basis (u, v) perpendicular to unit direction `dir`, the same for map rendering and lookup.
void ortho_basis(vec3 dir, out vec3 u, out vec3 v) {
    vec3 helper = abs(dir.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    u = normalize(cross(helper, dir));
    v = cross(dir, u);
}

// Fraction of the four texels around `uv` of `layer` whose stored distance is at least `dist` (bilinear
// percentage-closer filtering; never a filtered distance).
float pcf_2x2(sampler2DArray maps, int layer, vec2 uv, float dist, float bias) {
    ivec2 size = textureSize(maps, 0).xy;
    vec2 t = uv * vec2(size) - 0.5;
    ivec2 i0 = ivec2(floor(t));
    vec2 f = t - vec2(i0);
    float lit[4];
    for (int k = 0; k < 4; ++k) {
        ivec2 p = clamp(i0 + ivec2(k & 1, k >> 1), ivec2(0), size - 1);
        float stored = texelFetch(maps, ivec3(p, layer), 0).r;
        lit[k] = dist <= stored + bias ? 1.0 : 0.0;
    }
    return mix(mix(lit[0], lit[1], f.x), mix(lit[2], lit[3], f.x), f.y);
}

// Visibility of world point p from cube `cube` centred at c; n is the receiver normal (offset against acne).
float cube_visibility(sampler2DArray maps, uint cube, vec3 c, vec3 p, vec3 n) {
    float res = float(textureSize(maps, 0).x);
    // World size of one texel at the receiver's distance (a face spans 2 units of tangent at distance 1).
    float texel = 2.0 * length(p - c) / res;
    vec3 d = p + n * (1.5 * texel) - c;
    uint face = cube_face_of(d);
    vec3 fc = cube_face_coords(face, d);
    vec2 uv = 0.5 * (fc.xy / fc.z + 1.0);
    return pcf_2x2(maps, int(cube * 6u + face), uv, length(d), texel);
}

// Visibility of p in the orthographic map `layer` of a directional light travelling along dir, covering
// the square of half size `half_size` around `centre`.
float ortho_visibility(sampler2DArray maps, uint layer, vec3 dir, vec3 centre, float half_size, vec3 p, vec3 n) {
    float res = float(textureSize(maps, 0).x);
    float texel = 2.0 * half_size / res;
    vec3 u, v;
    ortho_basis(dir, u, v);
    vec3 q = p + n * (1.5 * texel) - centre;
    vec2 uv = 0.5 * (vec2(dot(q, u), dot(q, v)) / half_size + 1.0);
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) return 1.0;
    return pcf_2x2(maps, int(layer), uv, dot(q, dir) + half_size, texel);
}

#endif
