#version 460
#extension GL_GOOGLE_include_directive : require
// One level of the impostors' min pyramid (src/passes/impostor_pyramid.rs). Entry p of level l holds the nearest
// distances of the four blocks of level l - 1 below it (level 0: the texels of the cube distance maps), one vec4
// (children (2p.x, 2p.y), (2p.x + 1, 2p.y), (2p.x, 2p.y + 1), (2p.x + 1, 2p.y + 1)): the block of 2^l x 2^l texels
// holds the nearest surface they see as the least of its four, and one fetch tells the `pyramid` tracer
// (glsl/common/tracer_pyramid.glsl) about a block and its three siblings.
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0) uniform sampler2DArray distances;
layout(std430, binding = 1) buffer Pyramid {
    uvec4 header;       // x: levels above the texels, y: entries per face
    uvec4 offsets[4];   // where level l starts within a face: component l % 4 of entry l / 4
    vec4 children[];
} pyramid;

layout(push_constant) uniform Push {
    uint level;
    uint resolution;   // texels per side of level 0
} pc;

uint level_size(uint level) { return (pc.resolution + (1u << level) - 1u) >> level; }

uint entry(uint level, uint layer, uvec2 p) {
    return layer * pyramid.header.y + pyramid.offsets[level / 4u][level % 4u] + p.y * level_size(level) + p.x;
}

// The nearest distance block p of `level` holds (level 0: the texel).
float nearest(uint level, uint layer, uvec2 p) {
    if (level == 0u) return texelFetch(distances, ivec3(p, int(layer)), 0).r;
    vec4 c = pyramid.children[entry(level, layer, p)];
    return min(min(c.x, c.y), min(c.z, c.w));
}

void main() {
    uint n = level_size(pc.level);
    uvec3 id = gl_GlobalInvocationID;
    if (id.x >= n || id.y >= n) return;
    uint below = pc.level - 1u;
    // A partial block at the edge repeats its last child (the least of the four is unchanged).
    uvec2 last = uvec2(level_size(below) - 1u);
    vec4 c;
    for (uint i = 0u; i < 4u; ++i) c[i] = nearest(below, id.z, min(2u * id.xy + uvec2(i & 1u, i >> 1u), last));
    pyramid.children[entry(pc.level, id.z, id.xy)] = c;
}
