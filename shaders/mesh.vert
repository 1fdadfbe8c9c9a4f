#version 330 core
// The skinned mesh arrives already skinned (CPU path): world-space positions and unit normals.
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
uniform mat4 view_projection;
uniform vec3 tint;  // the character's colour (1, 1, 1: none), handed to the fragment shader
out vec3 v_normal;
out vec3 v_world;
out vec2 v_uv;
flat out vec3 v_tint;  // flat: a constant stays exact (interpolated, 1.0 may come out as 0.99999994)
void main() {
    v_normal = normal;
    v_world = position;
    v_uv = uv;
    v_tint = tint;
    gl_Position = view_projection * vec4(position, 1.0);
}
