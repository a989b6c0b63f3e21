#version 330 core
// Round points with a dark rim (so a control point reads on any background), plain lines.
in vec4 vColour;
uniform int uRoundPoints;
out vec4 fragColour;
void main() {
    if (uRoundPoints == 1) {
        float r = length(gl_PointCoord - vec2(0.5));
        if (r > 0.5) discard;
        fragColour = r > 0.36 ? vec4(0.05, 0.05, 0.07, vColour.a) : vColour;
        return;
    }
    fragColour = vColour;
}
