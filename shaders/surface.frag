#version 330 core
// Headlight Blinn-Phong with a hemisphere ambient; colour by a field through a diverging
// (cool-warm) map when uColourByField is set, else a light clay colour.
in vec3 vNormal;
in vec3 vWorld;
in float vScalar;
uniform vec3 uEye;
uniform int uColourByField;
uniform vec2 uRange;
uniform int uColourMap;    // 0 cool-warm, 1 viridis-like
uniform vec4 uColour;      // alpha < 1 for translucent overlays
uniform int uUseColour;    // 1: uColour instead of clay / field
uniform int uWire;         // 1: flat dark lines
uniform int uClip;         // 1: cut away the side of the slice plane where dot(uClipPlane, p) > 0
uniform vec4 uClipPlane;
out vec4 fragColour;

vec3 coolWarm(float t) {
    t = clamp(t, 0.0, 1.0);
    vec3 cool = vec3(0.230, 0.299, 0.754), mid = vec3(0.865, 0.865, 0.865), warm = vec3(0.706, 0.016, 0.150);
    return t < 0.5 ? mix(cool, mid, t * 2.0) : mix(mid, warm, (t - 0.5) * 2.0);
}

vec3 viridis(float t) {
    t = clamp(t, 0.0, 1.0);
    vec3 c0 = vec3(0.267, 0.005, 0.329), c1 = vec3(0.229, 0.322, 0.546), c2 = vec3(0.128, 0.567, 0.551),
         c3 = vec3(0.369, 0.789, 0.383), c4 = vec3(0.993, 0.906, 0.144);
    if (t < 0.25) return mix(c0, c1, t * 4.0);
    if (t < 0.5) return mix(c1, c2, (t - 0.25) * 4.0);
    if (t < 0.75) return mix(c2, c3, (t - 0.5) * 4.0);
    return mix(c3, c4, (t - 0.75) * 4.0);
}

void main() {
    if (uClip == 1 && dot(uClipPlane.xyz, vWorld) + uClipPlane.w > 0.0) discard;
    if (uWire == 1) { fragColour = vec4(0.05, 0.05, 0.07, 0.6); return; }
    vec3 n = normalize(vNormal);
    vec3 v = normalize(uEye - vWorld);
    if (dot(n, v) < 0.0) n = -n;  // back faces lit like front faces
    vec3 base = vec3(0.78, 0.74, 0.68);
    if (uColourByField == 1) {
        float t = (vScalar - uRange.x) / max(uRange.y - uRange.x, 1e-30);
        base = uColourMap == 1 ? viridis(t) : coolWarm(t);
    }
    if (uUseColour == 1) base = uColour.rgb;
    vec3 l = v;  // headlight
    vec3 h = normalize(l + v);
    float diffuse = max(dot(n, l), 0.0);
    float specular = pow(max(dot(n, h), 0.0), 48.0);
    float hemi = 0.5 + 0.5 * n.z;
    vec3 colour = base * (0.22 + 0.12 * hemi + 0.70 * diffuse) + vec3(0.18) * specular;
    fragColour = vec4(pow(colour, vec3(1.0 / 1.1)), uUseColour == 1 ? uColour.a : 1.0);
}
