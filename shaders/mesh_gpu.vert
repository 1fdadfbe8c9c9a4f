#version 330 core
// GPU skinning: the same equation, v' = sum_k w_k · M_{j_k} · v, with M_j = T_j^W · (T_j^Bind)^-1
// uploaded once per frame as a palette; normals get each joint's rotation (normal matrix) only.
const int MAX_JOINTS = 128;
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec4 joints;
layout(location = 4) in vec4 weights;
uniform mat4 view_projection;
uniform mat4 palette[MAX_JOINTS];
uniform mat3 normal_palette[MAX_JOINTS];
out vec3 v_normal;
out vec3 v_world;
out vec2 v_uv;
void main() {
    vec4 p = vec4(0.0);
    vec3 n = vec3(0.0);
    for (int k = 0; k < 4; ++k) {
        int j = int(joints[k]);
        p += weights[k] * (palette[j] * vec4(position, 1.0));
        n += weights[k] * (normal_palette[j] * normal);
    }
    v_normal = normalize(n);
    v_world = p.xyz;
    v_uv = uv;
    gl_Position = view_projection * vec4(p.xyz, 1.0);
}
