#version 330 core
// Surface and overlay meshes: world-space position and normal, one scalar for colouring.
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in float aScalar;
uniform mat4 uView;
uniform mat4 uProjection;
out vec3 vNormal;
out vec3 vWorld;
out float vScalar;
void main() {
    vNormal = aNormal;
    vWorld = aPosition;
    vScalar = aScalar;
    gl_Position = uProjection * uView * vec4(aPosition, 1.0);
}
