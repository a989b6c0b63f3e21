// Least-squares gradients (header part of FvMesh.h: a template over the boundary rule).
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>

namespace flowsculpt::solver {

namespace detail {

/// The least-squares gradients of K components of a cell field in one pass over the faces:
/// component i of cell c is field[c * stride + first + i], its boundary values
/// boundaryValue(b, first + i).
template <int K, typename BoundaryValue>
void leastSquaresGradients(const FvMesh& m, const double* field, int stride, int first, BoundaryValue& boundaryValue,
                           std::vector<Vec3>* gradient) {
    for (int i = 0; i < K; ++i) gradient[i].resize(std::size_t(m.cellCount));
    auto value = [&](std::int32_t cell, int i) { return field[std::size_t(cell) * std::size_t(stride) + std::size_t(first + i)]; };
    tbb::parallel_for(tbb::blocked_range<std::int32_t>(0, m.cellCount, 2048), [&](const tbb::blocked_range<std::int32_t>& r) {
        for (std::int32_t c = r.begin(); c != r.end(); ++c) {
            Vec3 rhs[K];
            for (std::int64_t k = m.cellFaceStart[std::size_t(c)]; k < m.cellFaceStart[std::size_t(c) + 1]; ++k) {
                const std::int64_t ref = m.cellFaces[std::size_t(k)];
                if (ref >= 0) {
                    const FvMesh::InternalFace& f = m.internal[std::size_t(ref)];
                    const bool own = f.owner == c;
                    const Vec3 d = own ? f.delta : -f.delta;
                    const std::int32_t other = own ? f.neighbour : f.owner;
                    const double w = 1.0 / dot(d, d);
                    for (int i = 0; i < K; ++i) rhs[i] += (w * (value(other, i) - value(c, i))) * d;
                } else {
                    const std::int32_t b = std::int32_t(~ref);
                    const FvMesh::BoundaryFace& bf = m.boundary[std::size_t(b)];
                    const Vec3 d = bf.centre - m.centre[std::size_t(c)];
                    const double w = 1.0 / dot(d, d);
                    for (int i = 0; i < K; ++i) rhs[i] += (w * (boundaryValue(b, first + i) - value(c, i))) * d;
                }
            }
            const auto& G = m.lsInverse[std::size_t(c)];
            for (int i = 0; i < K; ++i)
                gradient[i][std::size_t(c)] = {G[0] * rhs[i].x + G[1] * rhs[i].y + G[2] * rhs[i].z, G[3] * rhs[i].x + G[4] * rhs[i].y + G[5] * rhs[i].z,
                                               G[6] * rhs[i].x + G[7] * rhs[i].y + G[8] * rhs[i].z};
        }
    });
}

}  // namespace detail

template <typename BoundaryValue>
void leastSquaresGradient(const FvMesh& m, const double* field, int stride, int component, BoundaryValue boundaryValue,
                          std::vector<Vec3>& gradient) {
    detail::leastSquaresGradients<1>(m, field, stride, component, boundaryValue, &gradient);
}

template <typename BoundaryValue>
void leastSquaresGradient3(const FvMesh& m, const double* field, BoundaryValue boundaryValue, std::vector<Vec3> (&gradient)[3]) {
    detail::leastSquaresGradients<3>(m, field, 3, 0, boundaryValue, gradient);
}

}  // namespace flowsculpt::solver
