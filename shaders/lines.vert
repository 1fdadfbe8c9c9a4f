#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 colour;
uniform mat4 view_projection;
uniform float point_size;
out vec3 v_colour;
void main() {
    v_colour = colour;
    gl_PointSize = point_size;
    gl_Position = view_projection * vec4(position, 1.0);
}
