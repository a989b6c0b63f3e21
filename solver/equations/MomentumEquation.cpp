#include "solver/equations/MomentumEquation.h"

#include "solver/fv/Loops.h"

namespace flowsculpt::solver {

namespace {

FaceCondition conditionOf(BoundaryType t) {
    switch (t) {
    case BoundaryType::VelocityInlet: return FaceCondition::FixedValue;
    case BoundaryType::PressureOutlet: return FaceCondition::Outflow;
    case BoundaryType::Symmetry: return FaceCondition::Symmetry;
    case BoundaryType::Wall: return FaceCondition::Wall;
    }
    return FaceCondition::Wall;
}

/// U as interleaved doubles, the transport equation's view of a vector field.
const double* interleaved(const std::vector<Vec3>& U) {
    static_assert(sizeof(Vec3) == 3 * sizeof(double), "U is read as interleaved doubles");
    return reinterpret_cast<const double*>(U.data());
}

}  // namespace

MomentumEquation::MomentumEquation(const FvMesh& mesh, const CellStencil& stencil,
                                   const BoundaryFaces& boundary, const WallTreatment& walls,
                                   const std::vector<double>& fluidVolume, double viscosity,
                                   bool secondOrder, bool turbulent)
    : mesh_(mesh), stencil_(stencil), boundary_(boundary), walls_(walls), fluidVolume_(fluidVolume),
      nu_(viscosity), secondOrder_(secondOrder), turbulent_(turbulent), equation_(mesh, stencil) {
    const std::size_t n = std::size_t(mesh.cellCount), nb = mesh.boundary.size();
    condition_.resize(nb);
    for (std::size_t b = 0; b < nb; ++b) condition_[b] = conditionOf(boundary.type[b]);
    faceDiffusion_.resize(mesh.internal.size());
    for (std::size_t f = 0; f < mesh.internal.size(); ++f)
        faceDiffusion_[f] = nu_ * mesh.internal[f].coefficient;
    rAU_.assign(n, 0.0);
    rAUSimple_.assign(n, 0.0);
    wallPressureRise_.assign(nb, 0.0);
}

Vec3 MomentumEquation::boundaryVelocity(const FlowFields& f, std::size_t b) const {
    const FvMesh::BoundaryFace& bf = mesh_.boundary[b];
    const Vec3& cell = f.U[std::size_t(bf.owner)];
    switch (boundary_.type[b]) {
    case BoundaryType::VelocityInlet: return boundary_.velocity[b];
    case BoundaryType::Wall: {
        const Vec3 linear = WallTreatment::faceValue(bf, boundary_.velocity[b], cell);
        if (!turbulent_) return linear;
        // Along the wall on the law's tangent (lawSlopeRatio); across it, linear.
        const Vec3 along = tangential(linear - cell, bf.wallNormal);
        const double ratio = WallTreatment::lawSlopeRatio(
            nu_, f.wallViscosity[b], f.frictionVelocity[b], bf.distance, f.wallStress[b]);
        return linear - (1 - ratio) * along;
    }
    case BoundaryType::PressureOutlet: return cell;
    case BoundaryType::Symmetry: return tangential(cell, normalized(bf.area));
    }
    return Vec3{};
}

void MomentumEquation::gradients(FlowFields& f) {
    const std::size_t nb = mesh_.boundary.size();
    boundaryVelocity_.resize(nb);
    for (std::size_t b = 0; b < nb; ++b) boundaryVelocity_[b] = boundaryVelocity(f, b);
    stencilGradients<3>(
        stencil_, interleaved(f.U),
        [&](std::int32_t b, int comp) {
        return component(boundaryVelocity_[std::size_t(b)], comp);
        },
        f.gradU);
    // Walls: the face value follows the tangential part of the gradient of the last completed
    // iteration (lagged; an interrupted iteration leaves it as it was) and, on immersed walls,
    // the normal gradient the no-slip wall has: nu d2u_n/dn2 = -div_s(tau), by continuity.
    // (Plain walls keep a zero normal gradient.)
    walls_.footTractions(nu_, f.wallViscosity, f.U, f.gradP, footTraction_);
    forFaces(nb, [&](std::size_t b) {
        if (!walls_.movesAlongWall(b)) return;
        const FvMesh::BoundaryFace& bf = mesh_.boundary[b];
        wallPressureRise_[b] =
            -dot(bf.centre - mesh_.centre[std::size_t(bf.owner)], bf.wallNormal) *
            walls_.change(b, footTraction_).divergence;
    });
    stencilGradients<1>(
        stencil_, f.p.data(),
        [&](std::int32_t b, int) {
        const FvMesh::BoundaryFace& bf = mesh_.boundary[std::size_t(b)];
        const std::size_t P = std::size_t(bf.owner);
        switch (boundary_.type[std::size_t(b)]) {
        case BoundaryType::PressureOutlet: return boundary_.pressure[std::size_t(b)];
        case BoundaryType::Wall:
            return f.p[P] +
                   dot(tangential(f.wallGradP[P], bf.wallNormal), bf.centre - mesh_.centre[P]) +
                   wallPressureRise_[std::size_t(b)];
        default: return f.p[P];
        }
        },
        f.gradP);
}

void MomentumEquation::assemble(const FlowFields& f, double alpha) {
    const double nu = nu_;
    const double* velocity = interleaved(f.U);
    const bool turbulent = turbulent_;
    if (turbulent) effectiveViscosities(f);
    auto faceViscosity = [&](std::size_t fi) { return turbulent ? faceViscosity_[fi] : nu; };
    auto boundaryViscosity = [&](std::size_t b) {
        return turbulent ? nu + f.nut[std::size_t(mesh_.boundary[b].owner)] : nu;
    };
    equation_.assembleInternalFaces(velocity, f.gradU, f.flux, faceViscosity, faceDiffusion_,
                                    secondOrder_);
    if (turbulent) addTransposedStress(f);
    walls_.footTractions(nu, f.wallViscosity, f.U, f.gradP, footTraction_);
    equation_.assembleBoundaryFaces(
        condition_, f.boundaryFlux, velocity, boundaryViscosity,
        [&](std::size_t b, int k) { return component(boundary_.velocity[b], k); },
        [&](std::size_t b, std::size_t P) {
        // Shear on the wall's tangent plane: implicit on the whole vector, with the normal
        // part of the slip put back explicitly (the wall is impermeable through the flux),
        // less the shear's change from the foot to the face's centroid (explicit). In
        // turbulent flow the wall's viscosity is the law of the wall's, and the profile's
        // curvature (a viscous sublayer's) fades with it.
        const FvMesh::BoundaryFace& bf = mesh_.boundary[b];
        const double nuWall = f.wallViscosity[b];
        const double c = WallTreatment::coefficient(bf, nuWall);
        equation_.A.diagonal[P] += c;
        const Vec3 slip = f.U[P] - boundary_.velocity[b];
        const Vec3 keep = boundary_.velocity[b] + dot(slip, bf.wallNormal) * bf.wallNormal;
        const Vec3 wallward = (nu / nuWall) * WallTreatment::shearCurvature(bf, f.gradP[P]) -
                              bf.shearArea * walls_.change(b, footTraction_).shift;
        for (int k = 0; k < 3; ++k)
            equation_.source[std::size_t(k)][P] += c * component(keep, k) + component(wallward, k);
        });
    // Bounded convection: after an edit the mapped field pushes mass into the new wall, and
    // without it SIMPLEC's aP - sum(aN) went to zero and the velocity blew up. The pressure
    // force acts on the fluid part of a cut cell only.
    equation_.relax(
        alpha, velocity,
        [&](std::size_t c, int k) { return -component(f.gradP[c], k) * fluidVolume_[c]; },
        [&](std::size_t c, double h1) {
        const double V = fluidVolume_[c];
        const double aP = equation_.A.diagonal[c] / alpha;
        rAU_[c] = V / std::max(aP - h1, 1e-12 * aP);
        rAUSimple_[c] = V / aP;
        });
}

void MomentumEquation::effectiveViscosities(const FlowFields& f) {
    // The stress is nearly constant across the inner layer, where nu + nu_t grows linearly
    // with the wall distance: the flux between two cells is then that of the logarithmic mean
    // of their viscosities, (b - a) / ln(b / a), which reproduces the log law's velocity step
    // (u_tau / kappa) ln(y2 / y1) exactly. The linear mean gave 2 (y2 - y1) / (y1 + y2)
    // instead, 9 % short between the first two cells (y2 = 3 y1), and the plate's Cf came out
    // 4-9 % high. Where the two are close (away from walls) it is the linear mean.
    const std::size_t nf = mesh_.internal.size();
    faceViscosity_.resize(nf);
    forFaces(nf, [&](std::size_t fi) {
        const auto& face = mesh_.internal[fi];
        faceViscosity_[fi] = logarithmicMean(nu_ + f.nut[std::size_t(face.owner)],
                                             nu_ + f.nut[std::size_t(face.neighbour)]);
        faceDiffusion_[fi] = faceViscosity_[fi] * face.coefficient;
    });
}

void MomentumEquation::addTransposedStress(const FlowFields& f) {
    // The stress of a varying eddy viscosity is nu_t (grad U + grad U^T): the first part is in
    // the diffusion, the second, div(nu_t grad U^T) (zero for a uniform viscosity in
    // incompressible flow), goes in explicitly through the internal faces: component i of the
    // flux is nu_t sum_j du_j/dx_i S_j, with the face's gradient interpolated.
    const std::size_t nf = mesh_.internal.size();
    transposedFlux_.resize(nf);
    forFaces(nf, [&](std::size_t fi) {
        const auto& face = mesh_.internal[fi];
        const std::size_t P = std::size_t(face.owner), N = std::size_t(face.neighbour);
        const double w = face.weight;
        const double nut = faceViscosity_[fi] - nu_;
        Vec3 flux{0, 0, 0};
        for (int j = 0; j < 3; ++j) {
            const Vec3 gj = w * f.gradU[3 * P + std::size_t(j)] +
                            (1 - w) * f.gradU[3 * N + std::size_t(j)];  // grad u_j
            flux += component(face.area, j) * gj;
        }
        transposedFlux_[fi] = nut * flux;
    });
    forCells(mesh_.cellCount, [&](std::int32_t i) {
        const std::size_t c = std::size_t(i);
        Vec3 sum{0, 0, 0};
        for (std::int64_t k = stencil_.start[c]; k < stencil_.start[c + 1]; ++k) {
            const std::int32_t e = stencil_.face[std::size_t(k)];
            const Vec3& flux = transposedFlux_[CellStencil::faceIndex(e)];
            sum += e >= 0 ? flux : -1.0 * flux;
        }
        for (int k = 0; k < 3; ++k) equation_.source[std::size_t(k)][c] += component(sum, k);
    });
}

bool MomentumEquation::solve(FlowFields& f, int maxIterations, const std::function<bool()>& stop,
                             std::array<double, 3>& residual, std::int64_t& iterations) {
    const std::size_t n = std::size_t(mesh_.cellCount);
    std::vector<double>& x = work_;
    x.resize(3 * n);
    forCells(mesh_.cellCount, [&](std::int32_t i) {
        for (std::size_t k = 0; k < 3; ++k)
            x[3 * std::size_t(i) + k] = component(f.U[std::size_t(i)], int(k));
    });
    const std::array<double, 3> mean = equation_.means(x);
    const std::array<linear::SolveStats, 3> solved =
        equation_.solve(x, 0.05, maxIterations, stop, &product_);
    for (const linear::SolveStats& s : solved) iterations += s.iterations;
    if (solved[0].stopped) return false;
    residual = equation_.normalisedResiduals(mean, product_);
    forCells(mesh_.cellCount, [&](std::int32_t i) {
        f.U[std::size_t(i)] =
            Vec3{x[3 * std::size_t(i)], x[3 * std::size_t(i) + 1], x[3 * std::size_t(i) + 2]};
    });
    return true;
}

}  // namespace flowsculpt::solver
