#version 330 core
// GPU skinning: the same equation, v' = sum_k w_k · M_{j_k} · v, with M_j = T_j^W · (T_j^Bind)^-1
// uploaded once per frame as a palette of 3x4 matrices, three rows each (the last entry is the character
// root, for vertices no joint moves); normals get each joint's rotation (normal matrix) only, which
// arrives row by row, so it is applied from the left: n * N^T = N · n.
const int MAX_JOINTS = 256;
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec4 joints;
layout(location = 4) in vec4 weights;
uniform mat4 view_projection;
uniform vec4 palette[3 * MAX_JOINTS];
uniform mat3 normal_palette[MAX_JOINTS];
out vec3 v_normal;
out vec3 v_world;
out vec2 v_uv;
void main() {
    vec3 p = vec3(0.0);
    vec3 n = vec3(0.0);
    for (int k = 0; k < 4; ++k) {
        int j = int(joints[k]);
        vec4 v = vec4(position, 1.0);
        p += weights[k] * vec3(dot(palette[3 * j], v), dot(palette[3 * j + 1], v), dot(palette[3 * j + 2], v));
        n += weights[k] * (normal * normal_palette[j]);
    }
    v_normal = normalize(n);
    v_world = p;
    v_uv = uv;
    gl_Position = view_projection * vec4(p, 1.0);
}
