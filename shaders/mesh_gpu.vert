#version 330 core
// GPU skinning: the same equation, v' = sum_k w_k · M_{j_k} · v, with M_j = T_j^W · (T_j^Bind)^-1
// uploaded once per frame as a palette of 3x4 matrices, three rows each (the last entry is the character
// root, for vertices no joint moves); normals get each joint's rotation (normal matrix) only, which
// arrives row by row, so it is applied from the left: n * N^T = N · n.
// Dual-quaternion skinning (method 1, or 2 blended per vertex by `blend`): each joint's unit dual
// quaternion (two vec4: real x y z w, dual) and scale/shear matrix; the scale is blended linearly and
// applied first, the dual quaternions are blended in the heaviest joint's hemisphere, normalised, applied.
const int MAX_JOINTS = 256;
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec4 joints;
layout(location = 4) in vec4 weights;
layout(location = 5) in float blend;
uniform mat4 view_projection;
uniform vec4 palette[3 * MAX_JOINTS];
uniform mat3 normal_palette[MAX_JOINTS];
uniform int method;  // 0 linear, 1 dual quaternion, 2 blended per vertex
uniform vec4 dq_palette[2 * MAX_JOINTS];
uniform mat3 scale_palette[MAX_JOINTS];
out vec3 v_normal;
out vec3 v_world;
out vec2 v_uv;

vec3 rotate(vec4 q, vec3 v) {
    return v + 2.0 * cross(q.xyz, cross(q.xyz, v) + q.w * v);
}

void main() {
    vec3 p = vec3(0.0);
    vec3 n = vec3(0.0);
    for (int k = 0; k < 4; ++k) {
        int j = int(joints[k]);
        vec4 v = vec4(position, 1.0);
        p += weights[k] * vec3(dot(palette[3 * j], v), dot(palette[3 * j + 1], v), dot(palette[3 * j + 2], v));
        n += weights[k] * (normal * normal_palette[j]);
    }
    float beta = method == 1 ? 1.0 : (method == 2 ? blend : 0.0);
    if (beta > 0.0) {
        vec4 reference = dq_palette[2 * int(joints[0])];
        vec4 real = vec4(0.0);
        vec4 dual = vec4(0.0);
        mat3 s = mat3(0.0);
        for (int k = 0; k < 4; ++k) {
            int j = int(joints[k]);
            float w = weights[k];
            s += w * scale_palette[j];
            if (dot(dq_palette[2 * j], reference) < 0.0) w = -w;
            real += w * dq_palette[2 * j];
            dual += w * dq_palette[2 * j + 1];
        }
        float length_ = length(real);
        real /= length_;
        dual /= length_;
        vec3 t = 2.0 * (real.w * dual.xyz - dual.w * real.xyz + cross(real.xyz, dual.xyz));
        vec3 dq_position = rotate(real, s * position) + t;
        vec3 dq_normal = rotate(real, normal);
        p = mix(p, dq_position, beta);
        n = mix(n, dq_normal, beta);
    }
    v_normal = normalize(n);
    v_world = p;
    v_uv = uv;
    gl_Position = view_projection * vec4(p, 1.0);
}
