#version 330 core
in float v_alpha;
uniform vec3 shade;  // black for shadows; the player's marker is coloured
out vec4 colour;
void main() {
    colour = vec4(shade, v_alpha);
}
