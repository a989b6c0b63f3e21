#version 330 core
// The slice image is already colour-mapped on the CPU (RGBA8).
in vec2 vUv;
uniform sampler2D uImage;
out vec4 fragColour;
void main() { fragColour = texture(uImage, vUv); }
