#version 330 core
// A crowd's GPU skinning: every instance of one bind mesh in one draw call. Instance i's palette is laid out as
// mesh_gpu.vert's uniform array (its `joint_rows` skinning matrices as three vec4 rows, then as many normal
// rotations) and read from one texture buffer from i * 6 * joint_rows on; its tint from another (one texel each).
// The linear blend, with the same arithmetic as mesh_gpu.vert.
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec4 joints;
layout(location = 4) in vec4 weights;
uniform mat4 view_projection;
uniform int joint_rows;
uniform samplerBuffer palettes;
uniform samplerBuffer tints;
out vec3 v_normal;
out vec3 v_world;
out vec2 v_uv;
flat out vec3 v_tint;  // flat: a constant stays exact (interpolated, 1.0 may come out as 0.99999994)

void main() {
    vec3 p = vec3(0.0);
    vec3 n = vec3(0.0);
    vec4 v = vec4(position, 1.0);
    vec4 v_n = vec4(normal, 0.0);
    int base = gl_InstanceID * 6 * joint_rows;
    int normals = base + 3 * joint_rows;
    for (int k = 0; k < 4; ++k) {
        int j = 3 * int(joints[k]);
        p += weights[k] * vec3(dot(texelFetch(palettes, base + j), v), dot(texelFetch(palettes, base + j + 1), v),
                               dot(texelFetch(palettes, base + j + 2), v));
        n += weights[k] * vec3(dot(texelFetch(palettes, normals + j), v_n), dot(texelFetch(palettes, normals + j + 1), v_n),
                               dot(texelFetch(palettes, normals + j + 2), v_n));
    }
    v_normal = normalize(n);
    v_world = p;
    v_uv = uv;
    v_tint = texelFetch(tints, gl_InstanceID).rgb;
    gl_Position = view_projection * vec4(p, 1.0);
}
