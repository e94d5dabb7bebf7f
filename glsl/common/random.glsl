// Deterministic per-sample random numbers: a PCG32 stream seeded from (pixel, sample, seed).
#ifndef RANDOM_GLSL
#define RANDOM_GLSL

uint pcg_hash(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

struct Rng { uint state; };

Rng rng_seed(uint a, uint b, uint c) {
    return Rng(pcg_hash(a ^ pcg_hash(b ^ pcg_hash(c))));
}

// Uniform in [0, 1).
float rng_next(inout Rng r) {
    r.state = r.state * 747796405u + 2891336453u;
    uint word = ((r.state >> ((r.state >> 28u) + 4u)) ^ r.state) * 277803737u;
    return float(((word >> 22u) ^ word) >> 8u) * (1.0 / 16777216.0);
}

#endif
