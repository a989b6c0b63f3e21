#version 330 core
// The slice plane: a textured quad in world space.
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec2 aUv;
uniform mat4 uView;
uniform mat4 uProjection;
out vec2 vUv;
void main() {
    vUv = aUv;
    gl_Position = uProjection * uView * vec4(aPosition, 1.0);
}
