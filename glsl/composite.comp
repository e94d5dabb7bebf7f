#version 460
// Composite: the final radiance and the AOVs, packed per pixel for one readback copy.
// For now radiance = direct (emission + direct light); indirect terms join in later passes.
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0, rgba32f) uniform readonly image2D gb_position_depth;
layout(binding = 1, rgba32f) uniform readonly image2D gb_normal_roughness;
layout(binding = 2, rgba32f) uniform readonly image2D gb_base_metallic;
layout(binding = 3, rgba32f) uniform readonly image2D direct;

struct Pixel {
    vec4 radiance;
    vec4 direct;
    vec4 albedo;
    vec4 normal_depth;
};
layout(std430, binding = 4) writeonly buffer Out { Pixel pixels[]; };

void main() {
    ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(direct);
    if (any(greaterThanEqual(pixel, size))) return;
    vec4 pd = imageLoad(gb_position_depth, pixel);
    bool hit = pd.w > 0.0;
    vec3 d = imageLoad(direct, pixel).rgb;
    Pixel o;
    o.radiance = vec4(d, 1.0);
    o.direct = vec4(d, 1.0);
    o.albedo = hit ? vec4(imageLoad(gb_base_metallic, pixel).rgb, 1.0) : vec4(0.0);
    o.normal_depth = hit ? vec4(imageLoad(gb_normal_roughness, pixel).xyz, pd.w) : vec4(0.0);
    pixels[pixel.y * size.x + pixel.x] = o;
}
