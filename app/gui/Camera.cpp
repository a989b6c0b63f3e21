#include "app/gui/Camera.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>

namespace flowsculpt::gui {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

glm::dvec3 Camera::forward() const {
    return -glm::dvec3(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                       std::sin(pitch));
}
glm::dvec3 Camera::eye() const { return target - forward() * distance; }
glm::dvec3 Camera::right() const {
    return glm::normalize(glm::cross(forward(), glm::dvec3(0, 0, 1)));
}
glm::dvec3 Camera::up() const { return glm::cross(right(), forward()); }

glm::dmat4 Camera::view() const { return glm::lookAt(eye(), target, up()); }

glm::dmat4 Camera::projection() const {
    const double aspect = double(std::max(width, 1)) / double(std::max(height, 1));
    const double nearPlane = std::max(1e-6, distance * 1e-3), farPlane = distance * 1e3;
    if (orthographic) {
        const double h = distance * std::tan(0.5 * fovY);
        return glm::ortho(-h * aspect, h * aspect, -h, h, -farPlane, farPlane);
    }
    return glm::perspective(fovY, aspect, nearPlane, farPlane);
}

double Camera::pixelSize() const {
    return 2.0 * distance * std::tan(0.5 * fovY) / double(std::max(height, 1));
}

void Camera::orbit(double dx, double dy) {
    yaw -= dx * 0.008;
    pitch = std::clamp(pitch + dy * 0.008, -0.5 * kPi + 1e-3, 0.5 * kPi - 1e-3);
}

void Camera::pan(double dx, double dy) {
    const double s = pixelSize();
    target += (-dx * s) * right() + (dy * s) * up();
}

void Camera::zoomAt(double steps, double x, double y) {
    const double factor = std::pow(0.85, steps);
    // The point under the cursor on the target plane stays put.
    const Ray before = pixelRay(x, y);
    const glm::dvec3 n = forward();
    const double t = glm::dot(target - before.origin, n) / glm::dot(before.direction, n);
    const glm::dvec3 anchor = before.origin + t * before.direction;
    distance *= factor;
    target = anchor + (target - anchor) * factor;
}

void Camera::frame(const Aabb& box) {
    if (box.empty()) return;
    target = toGlm(box.center());
    const double radius = 0.5 * length(box.extent());
    distance = std::max(radius / std::sin(0.5 * fovY) * 1.05, 1e-6);
}

void Camera::fit(const Aabb& box, double margin) {
    if (box.empty()) return;
    target = toGlm(box.center());
    const double aspect = double(std::max(width, 1)) / double(std::max(height, 1));
    const double tanY = std::tan(0.5 * fovY) * (1 - margin), tanX = tanY * aspect;
    const glm::dvec3 r = right(), u = up(), f = forward();
    double needed = 1e-6, depth = 0;
    for (int k = 0; k < 8; ++k) {
        const Vec3 corner{(k & 1) ? box.max.x : box.min.x, (k & 2) ? box.max.y : box.min.y,
                          (k & 4) ? box.max.z : box.min.z};
        const glm::dvec3 o = toGlm(corner) - target;
        const double across = std::fabs(glm::dot(o, r)), upward = std::fabs(glm::dot(o, u));
        const double along = glm::dot(o, f);  // > 0: beyond the target
        depth = std::max(depth, -along);
        if (orthographic)
            needed = std::max({needed, across / tanX, upward / tanY});
        else
            needed = std::max({needed, across / tanX - along, upward / tanY - along});
    }
    distance = std::max(needed, 1.01 * depth + 1e-6);
}

void Camera::setView(AxisView v) {
    switch (v) {
    case AxisView::Iso:
        yaw = -0.8;
        pitch = 0.55;
        break;
    case AxisView::X:
        yaw = 0;
        pitch = 0;
        break;  // looking along -x
    case AxisView::MinusX:
        yaw = kPi;
        pitch = 0;
        break;
    case AxisView::Y:
        yaw = 0.5 * kPi;
        pitch = 0;
        break;  // looking along -y
    case AxisView::MinusY:
        yaw = -0.5 * kPi;
        pitch = 0;
        break;
    case AxisView::Z:
        yaw = -0.5 * kPi;
        pitch = 0.5 * kPi - 1e-3;
        break;  // from above
    case AxisView::MinusZ:
        yaw = -0.5 * kPi;
        pitch = -0.5 * kPi + 1e-3;
        break;
    }
}

Ray Camera::pixelRay(double x, double y) const {
    const double ndcX = 2.0 * x / std::max(width, 1) - 1.0;
    const double ndcY = 1.0 - 2.0 * y / std::max(height, 1);
    const double aspect = double(std::max(width, 1)) / double(std::max(height, 1));
    const double h = std::tan(0.5 * fovY);
    if (orthographic) {
        const glm::dvec3 o = eye() + right() * (ndcX * h * aspect * distance) +
                             up() * (ndcY * h * distance) - forward() * distance * 10.0;
        return {o, forward()};
    }
    const glm::dvec3 d =
        glm::normalize(forward() + right() * (ndcX * h * aspect) + up() * (ndcY * h));
    return {eye(), d};
}

bool Camera::project(const glm::dvec3& p, glm::dvec2& pixel) const {
    const glm::dvec4 c = projection() * view() * glm::dvec4(p, 1.0);
    if (c.w <= 0) return false;
    const glm::dvec3 ndc = glm::dvec3(c) / c.w;
    pixel = {(ndc.x + 1.0) * 0.5 * width, (1.0 - ndc.y) * 0.5 * height};
    return true;
}

glm::dvec3 Camera::viewPlaneStep(const glm::dvec3& at, double dx, double dy) const {
    const double depth = orthographic ? distance : glm::dot(at - eye(), forward());
    const double s = pixelSize() * depth / distance;
    return right() * (dx * s) - up() * (dy * s);
}

}  // namespace flowsculpt::gui
