#version 330 core
// GPU skinning: the same equation, v' = sum_k w_k · M_{j_k} · v, with M_j = T_j^W · (T_j^Bind)^-1
// uploaded once per frame in one array: for each of the `joint_rows` joints (the last is the character
// root, for vertices no joint moves) its 3x4 matrix as three vec4 rows, then, from `joint_rows` * 3 on,
// each joint's normal rotation (rotation only) as three rows (xyz).
// Dual-quaternion skinning (method 1, or 2 blended per vertex by `blend`): each joint's unit dual
// quaternion (two vec4: real x y z w, dual), then from `joint_rows` * 2 on its scale/shear matrix (three
// rows); the scale is blended linearly and applied first, the dual quaternions are blended in the
// heaviest joint's hemisphere, normalised, applied.
// Morph targets come first (v + sum_k m_k Δ_k, then the skin): `morph_count` active shapes, shape
// morph_shape[k] at weight morph_weight[k]; its deltas are in the texture buffer `morph_deltas`, two texels
// (position, normal) per GPU vertex, shape after shape of `morph_vertices` vertices each. Where
// `morph_in_palette`, shape k is shape k and its weight follows the palette, in the same upload: component
// k % 4 of palette[6 * joint_rows + k / 4].
const int MAX_JOINTS = 256;
const int MAX_MORPHS = 64;
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec4 joints;
layout(location = 4) in vec4 weights;
layout(location = 5) in float blend;
uniform mat4 view_projection;
uniform vec3 tint;  // the character's colour (1, 1, 1: none), handed to the fragment shader
uniform int joint_rows;
uniform vec4 palette[6 * MAX_JOINTS + MAX_MORPHS / 4];
uniform int method;  // 0 linear, 1 dual quaternion, 2 blended per vertex
uniform vec4 dq_palette[5 * MAX_JOINTS];
uniform samplerBuffer morph_deltas;
uniform int morph_vertices;
uniform int morph_count;
uniform int morph_shape[MAX_MORPHS];
uniform float morph_weight[MAX_MORPHS];
uniform bool morph_in_palette;
out vec3 v_normal;
out vec3 v_world;
out vec2 v_uv;
flat out vec3 v_tint;  // flat: a constant stays exact (interpolated, 1.0 may come out as 0.99999994)

vec3 rotate(vec4 q, vec3 v) {
    return v + 2.0 * cross(q.xyz, cross(q.xyz, v) + q.w * v);
}

void main() {
    vec3 p = vec3(0.0);
    vec3 n = vec3(0.0);
    vec3 bind = position;
    vec3 bind_normal = normal;
    for (int k = 0; k < morph_count; ++k) {
        float w = morph_in_palette ? palette[6 * joint_rows + k / 4][k % 4] : morph_weight[k];
        if (w == 0.0) continue;
        int texel = 2 * ((morph_in_palette ? k : morph_shape[k]) * morph_vertices + gl_VertexID);
        bind += w * texelFetch(morph_deltas, texel).xyz;
        bind_normal += w * texelFetch(morph_deltas, texel + 1).xyz;
    }
    vec4 v = vec4(bind, 1.0);
    vec4 v_n = vec4(bind_normal, 0.0);
    int normals = 3 * joint_rows;
    for (int k = 0; k < 4; ++k) {
        int j = 3 * int(joints[k]);
        p += weights[k] * vec3(dot(palette[j], v), dot(palette[j + 1], v), dot(palette[j + 2], v));
        n += weights[k] * vec3(dot(palette[normals + j], v_n), dot(palette[normals + j + 1], v_n),
                               dot(palette[normals + j + 2], v_n));
    }
    float beta = method == 1 ? 1.0 : (method == 2 ? blend : 0.0);
    if (beta > 0.0) {
        vec4 reference = dq_palette[2 * int(joints[0])];
        vec4 real = vec4(0.0);
        vec4 dual = vec4(0.0);
        vec4 s0 = vec4(0.0);
        vec4 s1 = vec4(0.0);
        vec4 s2 = vec4(0.0);
        int scales = 2 * joint_rows;
        for (int k = 0; k < 4; ++k) {
            int j = int(joints[k]);
            float w = weights[k];
            s0 += w * dq_palette[scales + 3 * j];
            s1 += w * dq_palette[scales + 3 * j + 1];
            s2 += w * dq_palette[scales + 3 * j + 2];
            if (dot(dq_palette[2 * j], reference) < 0.0) w = -w;
            real += w * dq_palette[2 * j];
            dual += w * dq_palette[2 * j + 1];
        }
        float length_ = length(real);
        real /= length_;
        dual /= length_;
        vec3 t = 2.0 * (real.w * dual.xyz - dual.w * real.xyz + cross(real.xyz, dual.xyz));
        vec3 dq_position = rotate(real, vec3(dot(s0, v), dot(s1, v), dot(s2, v))) + t;
        vec3 dq_normal = rotate(real, bind_normal);
        p = mix(p, dq_position, beta);
        n = mix(n, dq_normal, beta);
    }
    v_normal = normalize(n);
    v_world = p;
    v_uv = uv;
    v_tint = tint;
    gl_Position = view_projection * vec4(p, 1.0);
}
