#version 330 core
// Lines and points in one colour per vertex (the FFD lattice, cell edges).
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec4 aColour;
uniform mat4 uView;
uniform mat4 uProjection;
uniform float uPointSize;
out vec4 vColour;
void main() {
    vColour = aColour;
    gl_Position = uProjection * uView * vec4(aPosition, 1.0);
    gl_PointSize = uPointSize;
}
