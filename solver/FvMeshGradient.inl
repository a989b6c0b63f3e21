// Least-squares gradients (header part of FvMesh.h: a template over the boundary rule).
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>

namespace flowsculpt::solver {

template <typename BoundaryValue>
void leastSquaresGradient(const FvMesh& m, const double* field, int stride, int component, BoundaryValue boundaryValue,
                          std::vector<Vec3>& gradient) {
    gradient.resize(std::size_t(m.cellCount));
    tbb::parallel_for(tbb::blocked_range<std::int32_t>(0, m.cellCount, 2048), [&](const tbb::blocked_range<std::int32_t>& r) {
        for (std::int32_t c = r.begin(); c != r.end(); ++c) {
            const double vc = field[std::size_t(c) * std::size_t(stride) + std::size_t(component)];
            Vec3 rhs;
            for (std::int64_t k = m.cellFaceStart[std::size_t(c)]; k < m.cellFaceStart[std::size_t(c) + 1]; ++k) {
                const std::int64_t ref = m.cellFaces[std::size_t(k)];
                if (ref >= 0) {
                    const FvMesh::InternalFace& f = m.internal[std::size_t(ref)];
                    const bool own = f.owner == c;
                    const Vec3 d = own ? f.delta : -f.delta;
                    const std::int32_t other = own ? f.neighbour : f.owner;
                    const double w = 1.0 / dot(d, d);
                    rhs += (w * (field[std::size_t(other) * std::size_t(stride) + std::size_t(component)] - vc)) * d;
                } else {
                    const std::int32_t b = std::int32_t(~ref);
                    const double vb = boundaryValue(b, component);
                    const FvMesh::BoundaryFace& bf = m.boundary[std::size_t(b)];
                    const Vec3 d = bf.centre - m.centre[std::size_t(c)];
                    const double w = 1.0 / dot(d, d);
                    rhs += (w * (vb - vc)) * d;
                }
            }
            const auto& G = m.lsInverse[std::size_t(c)];
            gradient[std::size_t(c)] = {G[0] * rhs.x + G[1] * rhs.y + G[2] * rhs.z, G[3] * rhs.x + G[4] * rhs.y + G[5] * rhs.z,
                                        G[6] * rhs.x + G[7] * rhs.y + G[8] * rhs.z};
        }
    });
}

template <typename BoundaryValue>
void leastSquaresGradient3(const FvMesh& m, const double* field, BoundaryValue boundaryValue, std::vector<Vec3> (&gradient)[3]) {
    for (auto& g : gradient) g.resize(std::size_t(m.cellCount));
    tbb::parallel_for(tbb::blocked_range<std::int32_t>(0, m.cellCount, 2048), [&](const tbb::blocked_range<std::int32_t>& r) {
        for (std::int32_t c = r.begin(); c != r.end(); ++c) {
            const double* vc = field + 3 * std::size_t(c);
            Vec3 rhs[3];
            for (std::int64_t k = m.cellFaceStart[std::size_t(c)]; k < m.cellFaceStart[std::size_t(c) + 1]; ++k) {
                const std::int64_t ref = m.cellFaces[std::size_t(k)];
                if (ref >= 0) {
                    const FvMesh::InternalFace& f = m.internal[std::size_t(ref)];
                    const bool own = f.owner == c;
                    const Vec3 d = own ? f.delta : -f.delta;
                    const double* vo = field + 3 * std::size_t(own ? f.neighbour : f.owner);
                    const double w = 1.0 / dot(d, d);
                    for (int i = 0; i < 3; ++i) rhs[i] += (w * (vo[i] - vc[i])) * d;
                } else {
                    const std::int32_t b = std::int32_t(~ref);
                    const FvMesh::BoundaryFace& bf = m.boundary[std::size_t(b)];
                    const Vec3 d = bf.centre - m.centre[std::size_t(c)];
                    const double w = 1.0 / dot(d, d);
                    for (int i = 0; i < 3; ++i) rhs[i] += (w * (boundaryValue(b, i) - vc[i])) * d;
                }
            }
            const auto& G = m.lsInverse[std::size_t(c)];
            for (int i = 0; i < 3; ++i)
                gradient[i][std::size_t(c)] = {G[0] * rhs[i].x + G[1] * rhs[i].y + G[2] * rhs[i].z, G[3] * rhs[i].x + G[4] * rhs[i].y + G[5] * rhs[i].z,
                                               G[6] * rhs[i].x + G[7] * rhs[i].y + G[8] * rhs[i].z};
        }
    });
}

}  // namespace flowsculpt::solver
