#include "solver/walls/WallDistance.h"

#include "solver/walls/WallTreatment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace flowsculpt::solver {

namespace {

/// A wall point as the cells see it: the point, the wall's normal there, and how far along the
/// wall its tangent plane stands in for the wall (half the seeding cell: the next seed's
/// reach begins about there).
struct WallPoint {
    Vec3 point, normal;
    double reach = 0;

    /// The distance from x: to the tangent plane where x lies over its reach, to the reach's
    /// rim beyond (a convex edge: the wake of a trailing edge must not see the plane).
    double distance(const Vec3& x) const {
        const Vec3 v = x - point;
        const double height = dot(v, normal);
        const double beyond = std::max(0.0, length(v - height * normal) - reach);
        return std::sqrt(height * height + beyond * beyond);
    }
};

}  // namespace

std::vector<double> wallDistance(const FvMesh& mesh, const CellStencil& stencil,
                                 const std::vector<char>& wall) {
    const std::size_t n = std::size_t(mesh.cellCount);
    std::vector<double> distance(n, std::numeric_limits<double>::infinity());
    std::vector<WallPoint> nearest(n);  // per cell: its nearest wall point, in its own frame
    using Entry = std::pair<double, std::int32_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
    auto halfCell = [&](std::size_t c) {
        double shortest = std::numeric_limits<double>::infinity();
        for (std::int64_t k = stencil.start[c]; k < stencil.start[c + 1]; ++k)
            shortest = std::min(
                shortest,
                length(mesh.internal[CellStencil::faceIndex(stencil.face[std::size_t(k)])].delta));
        return 0.5 * (std::isfinite(shortest) ? shortest : std::cbrt(mesh.volume[c]));
    };
    auto seed = [&](std::size_t c, double d, const Vec3& point, const Vec3& normal) {
        if (!(d < distance[c])) return;
        distance[c] = d;
        nearest[c] = {point, normal, halfCell(c)};
        queue.push({d, std::int32_t(c)});
    };
    for (std::size_t b = 0; b < wall.size(); ++b) {
        if (!wall[b]) continue;
        const FvMesh::BoundaryFace& bf = mesh.boundary[b];
        const std::size_t P = std::size_t(bf.owner);
        seed(P, bf.distance, WallTreatment::foot(bf, mesh.centre[P]), bf.wallNormal);
    }
    // Immersed walls: the cells within the level set's band know their nearest surface point.
    for (const FvMesh::SurfacePoint& s : mesh.nearSurface) {
        const std::size_t c = std::size_t(s.cell);
        const Vec3 v = mesh.centre[c] - s.point;
        const double d = length(v);
        if (d > 0) seed(c, d, s.point, v / d);
    }
    if (queue.empty()) {
        Aabb box;
        for (const Vec3& c : mesh.centre) box.expand(c);
        distance.assign(n, std::max(length(box.extent()), 1e-30));
        return distance;
    }
    // Ties pop in cell order, so the result depends on nothing but the mesh.
    while (!queue.empty()) {
        const auto [d, cell] = queue.top();
        queue.pop();
        const std::size_t c = std::size_t(cell);
        if (d > distance[c]) continue;  // a stale entry
        for (std::int64_t k = stencil.start[c]; k < stencil.start[c + 1]; ++k) {
            const std::size_t o = std::size_t(stencil.other[std::size_t(k)]);
            const std::int32_t entry = stencil.face[std::size_t(k)];
            const Vec3& delta = mesh.internal[CellStencil::faceIndex(entry)].delta;
            // c's wall point in o's frame (through a periodic pair's translation)
            const Vec3 across = mesh.centre[c] + (entry >= 0 ? delta : -1.0 * delta);
            // Only a periodic pair's translation moves the point: between ordinary neighbours
            // centre + delta differs from the other centre by rounding, and points that
            // drifted by it offered ever so slightly shorter distances around cycles of cells
            // without end (the demo cascade's queue filled the memory).
            const Vec3 shift = mesh.centre[o] - across;
            const double step = length(delta);
            WallPoint offered = nearest[c];
            if (length(shift) > 1e-6 * step) offered.point += shift;
            const double dO = offered.distance(mesh.centre[o]);
            // A distance shorter by less than a billionth of the step is no news (the
            // tangent planes are not monotone along paths, so cells are relabelled).
            if (dO + 1e-9 * step < distance[o]) {
                distance[o] = dO;
                nearest[o] = offered;
                queue.push({dO, std::int32_t(o)});
            }
        }
    }
    return distance;
}

}  // namespace flowsculpt::solver
