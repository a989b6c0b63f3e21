#include "engine/geometry/Resolvability.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace flowsculpt {

LocalSizes localSizes(const TriMesh& mesh, const DynamicRayCaster& caster, double reach,
                      double offset) {
    const std::size_t n = mesh.vertices.size();
    std::vector<Vec3> normal(n, Vec3{0, 0, 0});
    for (const auto& t : mesh.triangles) {
        const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
        const Vec3 area = cross(b - a, c - a);  // twice the area, along the normal
        for (std::uint32_t v : t) normal[v] += area;
    }
    LocalSizes out;
    out.thickness.assign(n, float(reach));
    out.gap.assign(n, float(reach));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
            const double len = length(normal[i]);
            if (!(len > 0)) continue;
            const Vec3 nrm = (1 / len) * normal[i];
            const Vec3& p = mesh.vertices[i];
            if (auto hit = caster.firstHit(p - offset * nrm, -1.0 * nrm, reach))
                out.thickness[i] = float(hit->t + offset);
            if (auto hit = caster.firstHit(p + offset * nrm, nrm, reach))
                out.gap[i] = float(hit->t + offset);
        }
    });
    return out;
}

std::vector<float> cellsAcross(const LocalSizes& sizes, double cell) {
    std::vector<float> out(sizes.thickness.size());
    for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = float(std::min(sizes.thickness[i], sizes.gap[i]) / cell);
    return out;
}

}  // namespace flowsculpt
