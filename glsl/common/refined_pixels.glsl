// The pixel a screen pass's invocation shades (local size 8 x 8): at the first sub-pixel sample its own; from the
// second on, the k-th pixel of the list of refined pixels the first sample's composite wrote (the pass is then
// dispatched indirectly over that list: refined_dispatch.xyz its workgroups, .w the pixels in it). Define
// REFINED_LIST_BINDING before including.
#ifndef REFINED_PIXELS_GLSL
#define REFINED_PIXELS_GLSL

// The list's workgroups of 64 in rows of this many: a dispatch's x is limited (to 65535 on some devices, 4.2 M
// pixels), its y as well (1024 x 65535 x 64 pixels: more than a 16384 x 16384 image).
const uint REFINED_ROW_GROUPS = 1024u;

layout(std430, binding = REFINED_LIST_BINDING) buffer RefinedList {
    uvec4 refined_dispatch;
    uint refined_pixels[];
};

// False where the invocation has no pixel (outside the image, past the list's end).
bool screen_pixel(uint sample_index, ivec2 size, out ivec2 pixel) {
    if (sample_index == 0u) {
        pixel = ivec2(gl_GlobalInvocationID.xy);
        return all(lessThan(pixel, size));
    }
    uint k = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * 64u + gl_LocalInvocationIndex;
    pixel = ivec2(0);
    if (k >= refined_dispatch.w) return false;
    uint i = refined_pixels[k];
    pixel = ivec2(int(i % uint(size.x)), int(i / uint(size.x)));
    return true;
}

#endif
