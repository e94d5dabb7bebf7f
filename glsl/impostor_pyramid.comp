#version 460
#extension GL_GOOGLE_include_directive : require
// One level of the impostors' min pyramid (src/passes/impostor_pyramid.rs): each texel of level l holds the
// nearest distance of the 2x2 texels below it (level 0: the cube distance maps themselves), so a block of level l
// holds the nearest surface its 2^l x 2^l texels see. The `pyramid` tracer (glsl/common/tracer_pyramid.glsl)
// skips a block whose nearest surface lies beyond the ray's whole stretch in it.
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2DArray distances;
layout(std430, binding = 1) buffer Pyramid {
    uvec4 header;       // x: levels above the texels, y: floats per face
    uvec4 offsets[4];   // where level l starts within a face: component l % 4 of entry l / 4
    float nearest[];
} pyramid;

layout(push_constant) uniform Push {
    uint level;
    uint resolution;   // texels per side of level 0
} pc;

uint level_size(uint level) { return (pc.resolution + (1u << level) - 1u) >> level; }

float stored(uint level, uint layer, ivec2 p) {
    if (level == 0u) return texelFetch(distances, ivec3(p, int(layer)), 0).r;
    uint n = level_size(level);
    return pyramid.nearest[layer * pyramid.header.y + pyramid.offsets[level / 4u][level % 4u] + uint(p.y) * n
                           + uint(p.x)];
}

void main() {
    uint n = level_size(pc.level);
    uvec3 id = gl_GlobalInvocationID;
    if (id.x >= n || id.y >= n) return;
    uint below = pc.level - 1u;
    ivec2 last = ivec2(level_size(below) - 1u);
    float d = 1e38;
    for (int i = 0; i < 4; ++i) {
        ivec2 child = min(2 * ivec2(id.xy) + ivec2(i & 1, i >> 1), last);
        d = min(d, stored(below, id.z, child));
    }
    pyramid.nearest[id.z * pyramid.header.y + pyramid.offsets[pc.level / 4u][pc.level % 4u] + id.y * n + id.x] = d;
}
