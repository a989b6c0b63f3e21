// FlowSculpt viewer — an orbit camera with CAD/DCC conventions: orbit about a target, pan in
// the view plane, zoom towards the cursor, frame a box, axis views, perspective/orthographic.
#pragma once

#include "engine/core/Vec3.h"

#include <glm/glm.hpp>

namespace flowsculpt::gui {

struct Ray {
    glm::dvec3 origin;
    glm::dvec3 direction;  ///< unit
};

class Camera {
public:
    glm::dvec3 target{0.0};
    double distance = 1.0;
    double yaw = 0.6;     ///< radians about +z (world up)
    double pitch = 0.45;  ///< radians above the horizon
    double fovY = 0.7;    ///< radians
    bool orthographic = false;
    int width = 1280, height = 720;

    glm::dvec3 eye() const;
    glm::dvec3 forward() const;  ///< from eye to target, unit
    glm::dvec3 right() const;
    glm::dvec3 up() const;
    glm::dmat4 view() const;
    glm::dmat4 projection() const;
    /// World units per pixel at the target distance (pan and ortho scale).
    double pixelSize() const;

    /// Drag by (dx, dy) pixels.
    void orbit(double dxPixels, double dyPixels);
    void pan(double dxPixels, double dyPixels);
    /// Wheel steps (positive = in) keeping the point under the cursor (x, y) fixed.
    void zoomAt(double steps, double x, double y);
    /// Fits the box in view, keeping the direction.
    void frame(const Aabb& box);
    /// Frames `box` tightly in the current view: the target at its centre and the distance at
    /// which its corners just fit the viewport's width and height (a flat box, such as a
    /// slice's rectangle, fills the picture rather than its bounding sphere).
    /// @param margin  the fraction of the viewport left free around it
    void fit(const Aabb& box, double margin = 0.04);
    enum class AxisView { Iso, X, Y, Z, MinusX, MinusY, MinusZ };
    void setView(AxisView v);

    /// The ray through pixel (x, y) (origin top-left).
    Ray pixelRay(double x, double y) const;
    /// The world move, in the view plane through `at`, that follows a drag of (dx, dy) pixels.
    glm::dvec3 viewPlaneStep(const glm::dvec3& at, double dxPixels, double dyPixels) const;
    /// Pixel position of a world point (z in [-1, 1] when visible); false behind the camera.
    bool project(const glm::dvec3& p, glm::dvec2& pixel) const;
};

inline glm::dvec3 toGlm(const Vec3& v) { return {v.x, v.y, v.z}; }
inline Vec3 fromGlm(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

}  // namespace flowsculpt::gui
