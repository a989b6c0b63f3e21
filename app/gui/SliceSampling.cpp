#include "app/gui/SliceSampling.h"

#include "app/gui/Streamlines.h"
#include "engine/geometry/Document.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace flowsculpt::gui {

const std::vector<float>* turbulenceValues(SliceField f, const FlowSnapshot& snap) {
    const std::vector<float>* v = f == SliceField::ViscosityRatio ? &snap.viscosityRatio
                                  : f == SliceField::K            ? &snap.k
                                  : f == SliceField::Omega        ? &snap.omega
                                                                  : nullptr;
    return v && v->size() == snap.velocity.size() ? v : nullptr;
}

SliceSample sampleSlice(const SliceSettings& slice, const Document& doc, const FlowSnapshot* snap) {
    SliceSample out;
    render::SliceImage& img = out.image;
    const bool showFlow = slice.field != SliceField::Distance && snap && snap->cells;
    // A flow field shows without a solid (an empty box: the cavity); the distance needs one.
    img.visible = slice.visible && (!doc.geometry().empty() || showFlow);
    if (!img.visible) return out;
    // Over a flow field the slice spans the flow domain, else the geometry with a margin.
    const Aabb box =
        showFlow && !snap->domain.empty()
            ? snap->domain
            : doc.geometry().bounds().padded(0.1 * doc.geometry().bounds().largestExtent());
    const int a = std::clamp(slice.axis, 0, 2), u = (a + 1) % 3, v = (a + 2) % 3;
    const Vec3 e = box.extent();
    const double plane = box.min[a] + std::clamp(slice.position, 0.0, 1.0) * e[a];
    const double scale = double(slice.resolution) / std::max(e[u], e[v]);
    img.width = std::max(2, int(e[u] * scale));
    img.height = std::max(2, int(e[v] * scale));
    std::vector<Vec3> pts(std::size_t(img.width) * std::size_t(img.height));
    for (int j = 0; j < img.height; ++j)
        for (int i = 0; i < img.width; ++i) {
            Vec3 p;
            p[a] = plane;
            p[u] = box.min[u] + (i + 0.5) / img.width * e[u];
            p[v] = box.min[v] + (j + 0.5) / img.height * e[v];
            pts[std::size_t(j) * std::size_t(img.width) + std::size_t(i)] = p;
        }
    std::vector<float> d;
    doc.geometry().signedDistances(pts, d);
    if (showFlow) {
        // The solid repeats along periodic axes (the blade's images in the neighbouring pitches).
        for (int axis = 0; axis < 3; ++axis) {
            if (!snap->periodic[std::size_t(axis)]) continue;
            const double period = snap->domain.max[axis] - snap->domain.min[axis];
            for (double shift : {-period, period}) {
                std::vector<Vec3> moved = pts;
                for (Vec3& p : moved) p[axis] += shift;
                std::vector<float> e;
                doc.geometry().signedDistances(moved, e);
                for (std::size_t k = 0; k < d.size(); ++k) d[k] = std::min(d[k], e[k]);
            }
        }
    }
    const double band = doc.geometry().halfWidth(), h = doc.voxelSize();
    img.rgba.resize(pts.size() * 4);
    if (showFlow) {
        // A flow field on the fluid side; the solid grey; viridis for speeds, cool-warm else.
        std::vector<double> value(pts.size(), 0.0);
        std::vector<char> fluid(pts.size(), 0);
        std::vector<glm::vec2> inPlane(pts.size(), glm::vec2(0.0f));
        double lo = 1e300, hi = -1e300;
        const std::vector<float>* turbulence = turbulenceValues(slice.field, *snap);
        for (std::size_t k = 0; k < pts.size(); ++k) {
            if (d[k] < 0) continue;
            const std::int32_t c = snap->cells->nearest(pts[k]);
            if (c < 0) continue;
            const Vec3 vel = snap->velocity[std::size_t(c)];
            double val = 0;
            switch (slice.field) {
            case SliceField::Speed: val = length(vel); break;
            case SliceField::Ux: val = vel.x; break;
            case SliceField::Uy: val = vel.y; break;
            case SliceField::Uz: val = vel.z; break;
            case SliceField::Pressure: val = snap->pressure[std::size_t(c)]; break;
            case SliceField::ViscosityRatio:
            case SliceField::K:
            case SliceField::Omega:
                if (turbulence) val = (*turbulence)[std::size_t(c)];
                break;
            case SliceField::Distance: break;
            }
            inPlane[k] = glm::vec2(float(vel[u]), float(vel[v]));
            const double v = val;
            value[k] = v;
            fluid[k] = 1;
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
        if (hi <= lo) hi = lo + 1e-12;
        out.range = {lo, hi};
        for (std::size_t k = 0; k < pts.size(); ++k) {
            double r = 0.45, g = 0.47, b = 0.50, alpha = 0.9;
            if (fluid[k]) {
                const double t = (value[k] - lo) / (hi - lo);
                if (slice.field == SliceField::Speed || turbulence) {
                    const double c0[3] = {0.267, 0.005, 0.329}, c1[3] = {0.229, 0.322, 0.546},
                                 c2[3] = {0.128, 0.567, 0.551}, c3[3] = {0.369, 0.789, 0.383},
                                 c4[3] = {0.993, 0.906, 0.144};
                    const double* lo4[4] = {c0, c1, c2, c3};
                    const double* hi4[4] = {c1, c2, c3, c4};
                    const int seg = std::min(3, int(t * 4));
                    const double f = std::clamp(t * 4 - seg, 0.0, 1.0);
                    r = lo4[seg][0] + f * (hi4[seg][0] - lo4[seg][0]);
                    g = lo4[seg][1] + f * (hi4[seg][1] - lo4[seg][1]);
                    b = lo4[seg][2] + f * (hi4[seg][2] - lo4[seg][2]);
                } else if (t < 0.5) {
                    r = 0.230 + (0.865 - 0.230) * 2 * t;
                    g = 0.299 + (0.865 - 0.299) * 2 * t;
                    b = 0.754 + (0.865 - 0.754) * 2 * t;
                } else {
                    r = 0.865 + (0.706 - 0.865) * (2 * t - 1);
                    g = 0.865 + (0.016 - 0.865) * (2 * t - 1);
                    b = 0.865 + (0.150 - 0.865) * (2 * t - 1);
                }
            }
            if (std::fabs(d[k]) < 0.6 * h) {
                r = g = b = 0.05;
                alpha = 1.0;
            }
            img.rgba[4 * k] = std::uint8_t(std::clamp(r, 0.0, 1.0) * 255);
            img.rgba[4 * k + 1] = std::uint8_t(std::clamp(g, 0.0, 1.0) * 255);
            img.rgba[4 * k + 2] = std::uint8_t(std::clamp(b, 0.0, 1.0) * 255);
            img.rgba[4 * k + 3] = std::uint8_t(alpha * 255);
        }
        if (slice.streamlines) {
            const double seedU = std::clamp(slice.seedAt, 0.0, 1.0) * (img.width - 1);
            std::vector<glm::vec2> seeds;
            for (int s = 0; s < std::max(1, slice.seeds); ++s)
                seeds.emplace_back(float(seedU),
                                   float((s + 0.5) / std::max(1, slice.seeds) * img.height));
            // Periodic along an in-plane axis only where the slice spans exactly the domain.
            const std::array<bool, 2> wrap{snap->periodic[std::size_t(u)],
                                           snap->periodic[std::size_t(v)]};
            for (const auto& line :
                 traceStreamlines(img.width, img.height, inPlane, fluid, seeds, wrap))
                for (std::size_t i = 1; i < line.size(); ++i)
                    out.streamlinePixels +=
                        drawLine(img, line[i - 1], line[i], {245, 245, 245, 255});
        }
    } else {
        out.range = {-band, band};
        for (std::size_t k = 0; k < pts.size(); ++k) {
            // Blue inside the solid, warm near the surface outside fading to grey, the zero
            // contour dark; translucent away from the surface so the geometry stays visible.
            const double t = std::clamp(double(d[k]) / band, -1.0, 1.0);
            double r, g, b, alpha = 0.85;
            if (t < 0) {
                r = 0.20 + 0.35 * (1 + t);
                g = 0.32 + 0.35 * (1 + t);
                b = 0.80 + 0.1 * (1 + t);
            } else {
                r = 0.88 - 0.06 * t;
                g = 0.38 + 0.44 * t;
                b = 0.30 + 0.52 * t;
                alpha = 0.85 - 0.35 * t;
            }
            if (std::fabs(d[k]) < 0.6 * h) {
                r = g = b = 0.05;
                alpha = 1.0;
            }
            img.rgba[4 * k] = std::uint8_t(std::clamp(r, 0.0, 1.0) * 255);
            img.rgba[4 * k + 1] = std::uint8_t(std::clamp(g, 0.0, 1.0) * 255);
            img.rgba[4 * k + 2] = std::uint8_t(std::clamp(b, 0.0, 1.0) * 255);
            img.rgba[4 * k + 3] = std::uint8_t(std::clamp(alpha, 0.0, 1.0) * 255);
        }
    }
    auto corner = [&](double cu, double cv) {
        Vec3 p;
        p[a] = plane;
        p[u] = cu;
        p[v] = cv;
        return glm::vec3(float(p.x), float(p.y), float(p.z));
    };
    img.corners[0] = corner(box.min[u], box.min[v]);
    img.corners[1] = corner(box.max[u], box.min[v]);
    img.corners[2] = corner(box.max[u], box.max[v]);
    img.corners[3] = corner(box.min[u], box.max[v]);
    return out;
}

}  // namespace flowsculpt::gui
