// The camera as the screen-space passes see it (src/passes/sslgv.rs): a world point's pixel, and the world area
// of the surface a pixel sees.
#ifndef SCREEN_GLSL
#define SCREEN_GLSL

struct ScreenCamera {
    mat4 view_projection;
    vec4 eye_tan;      // xyz: camera position; w: tan(vertical fov / 2)
    vec4 forward;      // xyz: view direction
};

// The pixel world point p projects to, or (-1, -1) when it is off-screen or behind the camera.
ivec2 screen_pixel(ScreenCamera c, vec3 p, ivec2 size) {
    vec4 clip = c.view_projection * vec4(p, 1.0);
    if (clip.w <= 0.0) return ivec2(-1);
    vec2 ndc = clip.xy / clip.w;
    ivec2 pixel = ivec2(floor((ndc * 0.5 + 0.5) * vec2(size)));
    return all(greaterThanEqual(pixel, ivec2(0))) && all(lessThan(pixel, size)) ? pixel : ivec2(-1);
}

// World area of the surface at p (normal n) one pixel sees: the pixel's solid angle s^2 cos^3(a) (s its side on
// the image plane at distance 1, a its angle off the view axis) times dist^2 / |cos(view, n)|.
float pixel_area(ScreenCamera c, vec3 p, vec3 n, int height) {
    vec3 to_p = p - c.eye_tan.xyz;
    float dist = length(to_p);
    float cos_axis = dot(to_p, c.forward.xyz) / dist;
    float side = 2.0 * c.eye_tan.w / float(height);
    float cos_view = max(abs(dot(n, to_p / dist)), 0.05);
    return side * side * cos_axis * cos_axis * cos_axis * dist * dist / cos_view;
}

#endif
