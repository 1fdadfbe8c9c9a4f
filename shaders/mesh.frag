#version 330 core
// Blinn-Phong: one directional light plus ambient; the texture can be toggled off.
in vec3 v_normal;
in vec3 v_world;
in vec2 v_uv;
uniform sampler2D diffuse_map;
uniform int use_texture;
uniform vec3 base_colour;
flat in vec3 v_tint;  // a character's own colour: its materials' shading repainted in it, partly (1, 1, 1: none)
uniform vec3 light_direction;  // towards the light
uniform vec3 eye;
uniform float opacity;  // below 1: x-ray, the joints inside show through
out vec4 colour;
void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    vec3 l = normalize(light_direction);
    vec3 h = normalize(l + normalize(eye - v_world));
    vec3 material = use_texture == 1 ? texture(diffuse_map, v_uv).rgb : base_colour;
    float lightness = dot(material, vec3(0.299, 0.587, 0.114));
    vec3 albedo = all(equal(v_tint, vec3(1.0))) ? material
                : mix(material * v_tint, min(vec3(lightness) * v_tint * 1.8, vec3(1.0)), 0.7);
    float diffuse = max(dot(n, l), 0.0);
    float specular = pow(max(dot(n, h), 0.0), 32.0) * 0.15;
    colour = vec4(albedo * (0.28 + 0.72 * diffuse) + vec3(specular), opacity);
}
