#version 330 core
in float v_alpha;
out vec4 colour;
void main() {
    colour = vec4(0.0, 0.0, 0.0, v_alpha);
}
