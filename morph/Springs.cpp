#include "morph/Springs.h"

#include "engine/Error.h"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/Sparse>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace flowsculpt::morph {

std::vector<std::array<std::int32_t, 2>> meshEdges(const VolumeMesh& mesh) {
    std::vector<std::array<std::int32_t, 2>> edges;
    edges.reserve(mesh.facePoints.size());
    for (std::int64_t f = 0; f < mesh.faceCount(); ++f) {
        const int n = mesh.facePointCount(f);
        const std::int32_t* p = mesh.face(f);
        for (int i = 0; i < n; ++i) {
            const std::int32_t a = p[i], b = p[(i + 1) % n];
            edges.push_back({std::min(a, b), std::max(a, b)});
        }
    }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    return edges;
}

namespace {

/// Conjugate gradients with an incomplete-Cholesky preconditioner on one spring system.
Eigen::VectorXd solveSpd(const std::vector<Eigen::Triplet<double>>& triplets, const Eigen::VectorXd& rhs, double tolerance,
                         SpringReport& report) {
    const Eigen::Index n = rhs.size();
    Eigen::SparseMatrix<double> K(n, n);
    K.setFromTriplets(triplets.begin(), triplets.end());
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper, Eigen::IncompleteCholesky<double>> cg;
    cg.setTolerance(tolerance);
    cg.setMaxIterations(std::max<Eigen::Index>(1000, n / 10));
    cg.compute(K);
    if (cg.info() != Eigen::Success) throw Error("springs: the preconditioner could not be built");
    Eigen::VectorXd q = cg.solve(rhs);
    report.iterations = int(cg.iterations());
    report.error = cg.error();
    return q;
}

/// The springs with every sliding plane axis-aligned: per component c, the unknowns are the
/// free nodes and the sliding nodes whose planes do not have normal c (those hold c at 0).
SpringReport solveSpringsByComponent(const VolumeMesh& mesh, const std::vector<std::array<std::int32_t, 2>>& edges, SpringProblem& problem,
                                     double tolerance, double stiffnessExponent) {
    const std::size_t nn = mesh.points.size();
    std::vector<double> k(edges.size());
    for (std::size_t e = 0; e < edges.size(); ++e) {
        const double len = length(mesh.points[std::size_t(edges[e][0])] - mesh.points[std::size_t(edges[e][1])]);
        k[e] = len > 0 ? std::pow(len, -stiffnessExponent) : 0.0;
    }
    SpringReport report;
    report.edges = std::int64_t(edges.size());
    std::array<SpringReport, 3> parts;
    std::array<std::vector<double>, 3> solved;
    std::array<std::vector<std::int64_t>, 3> indexOf;
    tbb::parallel_for(0, 3, [&](int c) {
        std::vector<std::int64_t>& index = indexOf[std::size_t(c)];
        index.assign(nn, -1);
        std::vector<double> fixedValue(nn, 0.0);
        std::int64_t unknowns = 0;
        for (std::size_t i = 0; i < nn; ++i) {
            bool held = problem.motion[i] == NodeMotion::Prescribed;
            if (held) fixedValue[i] = problem.displacement[i][c];
            if (problem.motion[i] == NodeMotion::Sliding)
                for (const Vec3& n : problem.planes[i]) held = held || std::fabs(n[c]) > 0.5;  // normal along c: held at 0
            if (!held) index[i] = unknowns++;
        }
        parts[std::size_t(c)].unknowns = unknowns;
        if (unknowns == 0) return;
        std::vector<Eigen::Triplet<double>> triplets;
        triplets.reserve(edges.size() * 4);
        Eigen::VectorXd rhs = Eigen::VectorXd::Zero(unknowns);
        for (std::size_t e = 0; e < edges.size(); ++e) {
            if (k[e] == 0) continue;
            const std::size_t a = std::size_t(edges[e][0]), b = std::size_t(edges[e][1]);
            const std::int64_t ia = index[a], ib = index[b];
            if (ia >= 0) triplets.emplace_back(ia, ia, k[e]);
            if (ib >= 0) triplets.emplace_back(ib, ib, k[e]);
            if (ia >= 0 && ib >= 0) {
                triplets.emplace_back(ia, ib, -k[e]);
                triplets.emplace_back(ib, ia, -k[e]);
            } else if (ia >= 0) {
                rhs[ia] += k[e] * fixedValue[b];
            } else if (ib >= 0) {
                rhs[ib] += k[e] * fixedValue[a];
            }
        }
        std::vector<double>& out = solved[std::size_t(c)];
        out.assign(std::size_t(unknowns), 0.0);
        if (rhs.squaredNorm() == 0) return;  // nothing prescribed moves along c: exactly zero
        const Eigen::VectorXd q = solveSpd(triplets, rhs, tolerance, parts[std::size_t(c)]);
        for (std::int64_t i = 0; i < unknowns; ++i) out[std::size_t(i)] = q[i];
    });
    for (std::size_t i = 0; i < nn; ++i) {
        if (problem.motion[i] == NodeMotion::Prescribed) continue;
        Vec3 d;
        for (int c = 0; c < 3; ++c)
            if (indexOf[std::size_t(c)][i] >= 0 && !solved[std::size_t(c)].empty()) d[c] = solved[std::size_t(c)][std::size_t(indexOf[std::size_t(c)][i])];
        problem.displacement[i] = d;
    }
    for (const SpringReport& part : parts) {
        report.unknowns += part.unknowns;
        report.iterations = std::max(report.iterations, part.iterations);
        report.error = std::max(report.error, part.error);
    }
    return report;
}

}  // namespace

SpringReport solveSprings(const VolumeMesh& mesh, const std::vector<std::array<std::int32_t, 2>>& edges, SpringProblem& problem,
                          double tolerance, double stiffnessExponent) {
    const std::size_t nn = mesh.points.size();
    if (problem.motion.size() != nn || problem.displacement.size() != nn) throw Error("springs: problem size does not match the mesh");
    problem.planes.resize(nn);
    // Sliding planes that are all axis-aligned (the usual symmetry and 2D planes) leave the
    // three components independent: three scalar systems, solved side by side.
    bool axisAligned = true;
    for (std::size_t i = 0; i < nn && axisAligned; ++i)
        if (problem.motion[i] == NodeMotion::Sliding)
            for (const Vec3& n : problem.planes[i])
                axisAligned = axisAligned && std::max({std::fabs(n.x), std::fabs(n.y), std::fabs(n.z)}) > 1 - 1e-12;
    if (axisAligned) return solveSpringsByComponent(mesh, edges, problem, tolerance, stiffnessExponent);
    // Reduced unknowns: 3 per free node, 3 - (independent plane normals) per sliding node,
    // each expressed in an orthonormal basis of the allowed directions.
    std::vector<std::int64_t> first(nn, -1);
    std::vector<std::array<Vec3, 3>> basis(nn);
    std::vector<int> dofs(nn, 0);
    std::int64_t unknowns = 0;
    for (std::size_t i = 0; i < nn; ++i) {
        if (problem.motion[i] == NodeMotion::Prescribed) continue;
        std::vector<Vec3> normals;
        if (problem.motion[i] == NodeMotion::Sliding)
            for (const Vec3& n : problem.planes[i]) {
                // Gram-Schmidt against the normals kept so far.
                Vec3 v = n;
                for (const Vec3& q : normals) v -= dot(v, q) * q;
                if (length(v) > 1e-6) normals.push_back(normalized(v));
            }
        const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
        std::vector<Vec3> free;
        for (const Vec3& a : axes) {
            Vec3 v = a;
            for (const Vec3& q : normals) v -= dot(v, q) * q;
            for (const Vec3& q : free) v -= dot(v, q) * q;
            if (length(v) > 1e-6 && int(free.size()) < 3 - int(normals.size())) free.push_back(normalized(v));
        }
        dofs[i] = int(free.size());
        for (std::size_t k = 0; k < free.size(); ++k) basis[i][k] = free[k];
        if (dofs[i] > 0) {
            first[i] = unknowns;
            unknowns += dofs[i];
        }
    }
    SpringReport report;
    report.unknowns = unknowns;
    report.edges = std::int64_t(edges.size());
    if (unknowns == 0) return report;

    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(edges.size() * 12);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(unknowns);
    for (const auto& e : edges) {
        const std::size_t a = std::size_t(e[0]), b = std::size_t(e[1]);
        const double len = length(mesh.points[a] - mesh.points[b]);
        if (!(len > 0)) continue;
        const double k = std::pow(len, -stiffnessExponent);
        const std::size_t ends[2] = {a, b};
        for (int s = 0; s < 2; ++s) {
            const std::size_t i = ends[s], j = ends[1 - s];
            if (dofs[i] == 0) continue;
            // Row block of node i: k (d_i - d_j) projected on i's basis.
            for (int r = 0; r < dofs[i]; ++r) {
                // Structural zeros (orthogonal basis vectors: free nodes use the axes) are left out.
                for (int c = 0; c < dofs[i]; ++c) {
                    const double b = dot(basis[i][std::size_t(r)], basis[i][std::size_t(c)]);
                    if (b != 0) triplets.emplace_back(first[i] + r, first[i] + c, k * b);
                }
                if (dofs[j] > 0)
                    for (int c = 0; c < dofs[j]; ++c) {
                        const double b = dot(basis[i][std::size_t(r)], basis[j][std::size_t(c)]);
                        if (b != 0) triplets.emplace_back(first[i] + r, first[j] + c, -k * b);
                    }
                else if (problem.motion[j] == NodeMotion::Prescribed)
                    rhs[first[i] + r] += k * dot(basis[i][std::size_t(r)], problem.displacement[j]);
            }
        }
    }
    if (rhs.squaredNorm() == 0) {
        // Nothing prescribed moves: the free nodes stay exactly where they are.
        for (std::size_t i = 0; i < nn; ++i)
            if (problem.motion[i] != NodeMotion::Prescribed) problem.displacement[i] = Vec3{};
        return report;
    }
    const Eigen::VectorXd q = solveSpd(triplets, rhs, tolerance, report);
    for (std::size_t i = 0; i < nn; ++i) {
        if (problem.motion[i] == NodeMotion::Prescribed) continue;
        Vec3 d;
        for (int r = 0; r < dofs[i]; ++r) d += q[first[i] + r] * basis[i][std::size_t(r)];
        problem.displacement[i] = d;
    }
    return report;
}

}  // namespace flowsculpt::morph
