// Photon hit records (docs/ARCHITECTURE.md "Photon records"), written by every photon tracer and read by the
// gatherers; mirrored by `PhotonRecord` in src/passes/photons.rs. Photon p owns slots p * max_bounces .. (p + 1) *
// max_bounces, its hits in path order; slots after its last hit have flags PHOTON_UNUSED and are zero otherwise.
#ifndef PHOTON_RECORDS_GLSL
#define PHOTON_RECORDS_GLSL

// 64 bytes (std430 packs a scalar after a vec3 into its 16 bytes).
struct PhotonRecord {
    vec3 position;           // hit point
    uint flags;              // below
    vec3 normal;             // shading normal on the side the photon came from
    uint material;
    vec3 direction;          // unit direction the photon travelled
    float segment;           // length of the segment that ended here: its origin is position - segment * direction
    vec3 flux;               // flux arriving (W), before the bounce
    uint albedo;             // what the LGV re-emits as Lambertian (photons.comp), pack_albedo below
};

// Bits 0-7: scattering events before this hit (0 = straight from the light).
const uint PHOTON_BOUNCES_MASK = 0xffu;
// Every earlier scattering event was a delta one (mirror, smooth dielectric); true for first hits, so a caustic
// arrival (L S+ D) is this flag with a bounce count above 0.
const uint PHOTON_SPECULAR_ONLY = 0x100u;
const uint PHOTON_UNUSED = 0xffffffffu;

// Albedo in [0, 1] as the square roots of its channels in 11, 11 and 10 bits (a gamma of 2, like sRGB: relative
// error below 0.2% above 5% albedo). Mirrored by `unpack_albedo` in src/passes/photons.rs.
uint pack_albedo(vec3 albedo) {
    vec3 q = round(sqrt(clamp(albedo, 0.0, 1.0)) * vec3(2047.0, 2047.0, 1023.0));
    return uint(q.r) | (uint(q.g) << 11) | (uint(q.b) << 22);
}

vec3 unpack_albedo(uint packed) {
    vec3 q = vec3(packed & 0x7ffu, (packed >> 11) & 0x7ffu, packed >> 22) / vec3(2047.0, 2047.0, 1023.0);
    return q * q;
}

// Per photon: the flux it left its light with (W), its number of records, the ray it escaped the scene along
// (escape_dir 0 when it did not escape), the segments it traced (bits 0-15; bits 16-31: those an impostor
// tracer handed to the BVH, tracers.glsl) and the impostor texels fetched for them.
struct PhotonEmitted {
    vec3 flux;
    uint hits;
    vec3 escape_origin;
    uint segments;
    vec3 escape_dir;
    uint fetches;
};

#endif
