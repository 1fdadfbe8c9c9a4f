#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in float alpha;
uniform mat4 view_projection;
out float v_alpha;
void main() {
    v_alpha = alpha;
    gl_Position = view_projection * vec4(position, 1.0);
}
