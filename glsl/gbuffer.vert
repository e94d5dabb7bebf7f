#version 460
// Camera G-buffer: world position, shading normal, both uv sets, vertex colour (COLOR_0) and tangent per fragment.
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec4 color;
layout(location = 4) in vec4 tangent;
layout(location = 5) in vec2 uv1;

layout(location = 0) out vec3 world_position;
layout(location = 1) out vec3 world_normal;
layout(location = 2) out vec2 tex_uv;
layout(location = 3) out vec4 vertex_color;
layout(location = 4) out vec4 vertex_tangent;
layout(location = 5) out vec2 tex_uv1;

layout(push_constant) uniform Push {
    mat4 view_projection;
    vec4 eye;
    vec4 forward;
    uint material;
} pc;

void main() {
    world_position = position;
    world_normal = normal;
    tex_uv = uv;
    vertex_color = color;
    vertex_tangent = tangent;
    tex_uv1 = uv1;
    gl_Position = pc.view_projection * vec4(position, 1.0);
}
