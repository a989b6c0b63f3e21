// FlowSculpt solver — the transport-equation part: a steady convection–diffusion equation of a
// K-component cell field (K = 1: a scalar such as ν̃, k, ω or T; K = 3: the velocity) on the
// finite-volume mesh, assembled into one matrix whose off-diagonals the components share:
//
//   * convection: implicit upwind, with bounded linear upwind (the upwind value extrapolated
//     along its gradient and clipped to the range of the two cells) as a deferred correction;
//     "bounded" as OpenFOAM's bounded Gauss: the net outflow leaves the diagonal;
//   * diffusion: implicit over the orthogonal part of each face, the non-orthogonal part
//     (refinement interfaces, cut cells) explicit from the face gradient;
//   * boundary faces: a fixed value, an outflow (zero gradient, backflow brought in at the
//     cell's value), a symmetry plane (a vector's normal component held at zero) or a wall,
//     whose flux the caller's wall treatment adds;
//   * sources and under-relaxation (Patankar's implicit form), and the linear solve
//     (Jacobi-preconditioned BiCGStab, the K components in lock step).
//
// The kernels are short loops over faces or cells; an equation is a driver that calls them in
// order with its own diffusivity, boundary values and sources (see MomentumEquation and
// PassiveScalar). Every sum runs in a fixed order, so any number of threads gives the same bits.
#pragma once

#include "engine/linear/LinearAlgebra.h"
#include "solver/fv/FvMesh.h"
#include "solver/fv/Loops.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

namespace flowsculpt::solver {

/// How a boundary face closes its cell's equation.
enum class FaceCondition : std::uint8_t {
    FixedValue,  ///< a prescribed value (inlets; walls of a scalar with a fixed wall value)
    Outflow,     ///< zero gradient; inflow through it carries the cell's own value
    Symmetry,    ///< no flux; for a vector the normal component is held at zero
    Wall,        ///< the wall treatment adds the flux (the caller's hook)
    ZeroFlux,    ///< nothing crosses (an adiabatic wall for a scalar)
};

template <int K>
class TransportEquation {
public:
    static_assert(K == 1 || K == 3, "scalar or vector equations");

    /// @param mesh    the finite-volume mesh; the matrix has its stencil's pattern
    /// @param stencil the cells' faces as the gather loops walk them (buildCellStencil)
    TransportEquation(const FvMesh& mesh, const CellStencil& stencil)
        : mesh_(mesh), stencil_(stencil) {
        const std::size_t n = std::size_t(mesh.cellCount);
        A.rows = mesh.cellCount;
        A.start = stencil.start;
        A.column = stencil.other;
        A.value.assign(A.column.size(), 0.0);
        A.diagonal.assign(n, 0.0);
        for (int k = 0; k < K; ++k) {
            diagonal[std::size_t(k)].assign(n, 0.0);
            source[std::size_t(k)].assign(n, 0.0);
        }
        netOutflow.assign(n, 0.0);
        offDiagonalSum.assign(n, 0.0);
    }

    /// The shared part: off-diagonal entries, and the diagonal's part all components share.
    linear::SparseMatrix A;
    /// Per component: its own diagonal terms (symmetry planes), and after relax() the whole
    /// (relaxed) diagonal of its system.
    std::array<std::vector<double>, K> diagonal;
    std::array<std::vector<double>, K> source;
    std::vector<double> netOutflow;      ///< per cell: the sum of its outward face fluxes
    std::vector<double> offDiagonalSum;  ///< per cell: its row's off-diagonal sum (after relax)

    /// Convection and diffusion through the internal faces: per face its explicit fluxes
    /// (non-orthogonal diffusion, the deferred high-order convection), then per cell the sums
    /// over its faces into the matrix row, the sources and the net outflow. Resets the
    /// components' own diagonals.
    /// @param x            the field, K interleaved components per cell
    /// @param gradient     its gradient, gradient[K c + k]
    /// @param flux         volume flux per internal face, owner to neighbour
    /// @param gamma        gamma(face): the diffusivity at internal face `face`
    /// @param faceDiffusion per internal face: gamma times FvMesh::InternalFace::coefficient
    /// @param secondOrder  bounded linear upwind (else upwind)
    /// @param limitedGradient  when given, linear upwind from this gradient (limited by the
    ///                     caller, smoothly, so the face values need no clamp) in place of the
    ///                     clamped extrapolation of `gradient`
    template <typename Diffusivity>
    void assembleInternalFaces(const double* x, const std::vector<Vec3>& gradient,
                               const std::vector<double>& flux, Diffusivity&& gamma,
                               const std::vector<double>& faceDiffusion, bool secondOrder,
                               const std::vector<Vec3>* limitedGradient = nullptr) {
        for (int k = 0; k < K; ++k)
            std::fill(diagonal[std::size_t(k)].begin(), diagonal[std::size_t(k)].end(), 0.0);
        const std::size_t nf = mesh_.internal.size();
        faceSource_.resize(std::size_t(K) * nf);
        forFaces(nf, [&](std::size_t fi) {
            const auto& f = mesh_.internal[fi];
            const std::size_t P = std::size_t(f.owner), N = std::size_t(f.neighbour);
            const double F = flux[fi];
            const bool fromOwner = F > 0;
            const std::size_t up = fromOwner ? P : N, down = fromOwner ? N : P;
            const Vec3 r =
                fromOwner ? (f.centre - mesh_.centre[P]) : (f.centre - (mesh_.centre[P] + f.delta));
            const double g = gamma(fi);
            for (std::size_t c = 0; c < std::size_t(K); ++c) {
                const Vec3 gf =
                    f.weight * gradient[K * P + c] + (1 - f.weight) * gradient[K * N + c];
                double explicitFlux = g * dot(f.correction, gf);  // into the owner
                if (limitedGradient && F != 0) {
                    explicitFlux -= F * dot((*limitedGradient)[K * up + c], r);
                } else if (secondOrder && F != 0) {
                    const double uU = x[K * up + c], uD = x[K * down + c];
                    const double ho = std::clamp(uU + dot(gradient[K * up + c], r),
                                                 std::min(uU, uD), std::max(uU, uD));
                    explicitFlux -= F * (ho - uU);
                }
                faceSource_[K * fi + c] = explicitFlux;
            }
        });
        // Each cell sums its own faces (the gather half of the face loop): the loop over cells
        // runs in parallel without races and gives the same bits on any number of threads.
        forCells(mesh_.cellCount, [&](std::int32_t i) {
            const std::size_t c = std::size_t(i);
            double diag = 0, src[K] = {}, outflow = 0;
            for (std::int64_t k = A.start[c]; k < A.start[c + 1]; ++k) {
                const std::int32_t e = stencil_.face[std::size_t(k)];
                const bool own = e >= 0;
                const std::size_t fi = CellStencil::faceIndex(e);
                const double sign = own ? 1.0 : -1.0;
                const double F = sign * flux[fi], D = faceDiffusion[fi];  // F outward
                diag += D + std::max(F, 0.0);
                outflow += F;
                A.value[std::size_t(k)] = -D - std::max(-F, 0.0);
                for (int j = 0; j < K; ++j) src[j] += sign * faceSource_[K * fi + std::size_t(j)];
            }
            A.diagonal[c] = diag;
            netOutflow[c] = outflow;
            for (int k = 0; k < K; ++k) source[std::size_t(k)][c] = src[k];
        });
    }

    /// The boundary faces, in face order: each adds its flux to its cell (the net outflow too).
    /// @param condition     per boundary face
    /// @param boundaryFlux  outward volume flux per boundary face
    /// @param x             the field (K interleaved per cell): backflow at outflow faces
    /// @param gamma         gamma(b): the diffusivity at boundary face b
    /// @param fixedValue    fixedValue(b, k): component k of the prescribed value at face b
    /// @param wall          wall(b, P): adds wall face b's flux to its cell P (A.diagonal, source)
    template <typename Diffusivity, typename FixedValue, typename Wall>
    void assembleBoundaryFaces(const std::vector<FaceCondition>& condition,
                               const std::vector<double>& boundaryFlux, const double* x,
                               Diffusivity&& gamma, FixedValue&& fixedValue, Wall&& wall) {
        for (std::size_t b = 0; b < mesh_.boundary.size(); ++b) {
            const auto& bf = mesh_.boundary[b];
            const std::size_t P = std::size_t(bf.owner);
            netOutflow[P] += boundaryFlux[b];
            const double area = length(bf.area);
            const double D = gamma(b) * area / std::max(bf.distance, 1e-30);
            const Vec3 normal = bf.area / area;
            switch (condition[b]) {
            case FaceCondition::Wall: wall(b, P); break;
            case FaceCondition::FixedValue: {
                const double F = boundaryFlux[b];
                A.diagonal[P] += D + std::max(F, 0.0);
                for (int k = 0; k < K; ++k)
                    source[std::size_t(k)][P] += (D + std::max(-F, 0.0)) * fixedValue(b, k);
                break;
            }
            case FaceCondition::Outflow: {
                const double F = boundaryFlux[b];
                if (F >= 0)
                    A.diagonal[P] += F;
                else  // backflow: bring in the cell's own value, explicitly
                    for (int k = 0; k < K; ++k)
                        source[std::size_t(k)][P] += -F * x[std::size_t(K) * P + std::size_t(k)];
                break;
            }
            case FaceCondition::Symmetry:
                if constexpr (K == 3)
                    for (int k = 0; k < 3; ++k)
                        if (std::fabs(component(normal, k)) > 0.5)
                            diagonal[std::size_t(k)][P] += D;  // normal component held at zero
                break;
            case FaceCondition::ZeroFlux: break;
            }
        }
    }

    /// Bounded convection and under-relaxation (Patankar): the net outflow leaves the shared
    /// diagonal, each component's diagonal becomes (shared + own) / alpha and its source gains
    /// extra(c, k) + (1 - alpha) a_P x. At convergence the net outflow is zero and the solution
    /// is the unrelaxed one. perCell(c, h1) follows in the same pass, with h1 = -(the row's
    /// off-diagonal sum) (the momentum equation's SIMPLEC coefficients).
    template <typename Extra, typename PerCell>
    void relax(double alpha, const double* x, Extra&& extra, PerCell&& perCell) {
        forCells(mesh_.cellCount, [&](std::int32_t i) {
            const std::size_t c = std::size_t(i);
            A.diagonal[c] -= netOutflow[c];
            for (std::size_t k = 0; k < std::size_t(K); ++k) {
                diagonal[k][c] = (A.diagonal[c] + diagonal[k][c]) / alpha;
                source[k][c] += extra(c, int(k)) + (1 - alpha) * diagonal[k][c] * x[K * c + k];
            }
            double h1 = 0;
            for (std::int64_t j = A.start[c]; j < A.start[c + 1]; ++j)
                h1 -= A.value[std::size_t(j)];
            offDiagonalSum[c] = -h1;
            perCell(c, h1);
        });
    }

    /// Solves the K systems (Jacobi-preconditioned BiCGStab, in lock step for K = 3).
    /// @param x              K interleaved values per cell: start values in, solution out
    /// @param initialProduct receives A x at the start values (interleaved), for residuals()
    /// @param stop           asked before every iteration; true abandons the solve
    std::array<linear::SolveStats, K> solve(std::vector<double>& x, double relTol, int maxIter,
                                            const std::function<bool()>& stop,
                                            std::vector<double>* initialProduct) const {
        if constexpr (K == 3) {
            const std::array<const std::vector<double>*, 3> d{&diagonal[0], &diagonal[1],
                                                              &diagonal[2]},
                b{&source[0], &source[1], &source[2]};
            return linear::solveBiCGStab3(A, d, b, x, relTol, maxIter, stop, initialProduct);
        } else {
            return {linear::solveBiCGStab(A, diagonal[0], source[0], x, relTol, maxIter, stop,
                                          initialProduct)};
        }
    }

    /// The components' residuals normalised as OpenFOAM does, Σ|b - Ax| / (Σ|Ax - A x̄| +
    /// Σ|b - A x̄| + tiny), x̄ = mean(x), from A x at the start of their solve (`product`,
    /// interleaved) and the means of x (A x̄ is x̄ times the row sums: the component's diagonal
    /// plus the shared off-diagonal sum). Sums in a fixed order.
    std::array<double, K> normalisedResiduals(const std::array<double, K>& mean,
                                              const std::vector<double>& product) const {
        const std::size_t n = std::size_t(mesh_.cellCount);
        std::vector<double>&residual = workResidual_, &scale = workScale_;
        residual.resize(K * n);
        scale.resize(K * n);
        forCells(std::int32_t(n), [&](std::int32_t i) {
            const std::size_t c = std::size_t(i);
            for (std::size_t k = 0; k < std::size_t(K); ++k) {
                const double Am = mean[k] * (diagonal[k][c] + offDiagonalSum[c]);
                const double Ax = product[K * c + k], b = source[k][c];
                residual[K * c + k] = std::fabs(b - Ax);
                scale[K * c + k] = std::fabs(Ax - Am) + std::fabs(b - Am);
            }
        });
        std::array<double, K> out;
        if constexpr (K == 3) {
            const std::array<double, 3> r = linear::sum3(residual), d = linear::sum3(scale);
            for (int k = 0; k < 3; ++k)
                out[std::size_t(k)] = r[std::size_t(k)] / (d[std::size_t(k)] + 1e-300);
        } else {
            out[0] = linear::sum(residual) / (linear::sum(scale) + 1e-300);
        }
        return out;
    }

    /// The means of the K components of x (interleaved), in a fixed order.
    std::array<double, K> means(const std::vector<double>& x) const {
        std::array<double, K> mean;
        if constexpr (K == 3)
            mean = linear::sum3(x);
        else
            mean[0] = linear::sum(x);
        for (double& m : mean) m /= double(std::max<std::size_t>(std::size_t(mesh_.cellCount), 1));
        return mean;
    }

private:
    const FvMesh& mesh_;
    const CellStencil& stencil_;
    std::vector<double> faceSource_;  ///< K per internal face: the explicit fluxes (work)
    mutable std::vector<double> workResidual_, workScale_;  ///< normalisedResiduals' work
};

}  // namespace flowsculpt::solver
