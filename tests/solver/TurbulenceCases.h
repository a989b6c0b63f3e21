// Shared set-ups for the turbulence tests and benchmarks: NASA's Turbulence Modeling Resource
// cases on octree meshes (https://turbmodels.larc.nasa.gov), and what is read off them.
#pragma once

#include "solver/SolverCases.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

namespace flowsculpt::test {

/// The TMR's zero-pressure-gradient flat plate (case 2DZP): Re = 5e6 per unit length, the
/// plate from x = 0 to 2 with a symmetry plane ahead of it from x = -1/3, at U = 1 with
/// nu = 2e-7. Inflow nu~ = 3 nu (SA) or the TMR's k and omega (SST: mu_t / mu = 0.009 at an
/// intensity of 0.039 %), a symmetry plane on top at y = 1 (the TMR's far field, nearly
/// parallel flow there), a pressure outlet. The wall is refined in layers: the finest level
/// `finest` (Delta y = 0.125 / 2^finest) to y = 8 finest cells, each coarser level twice as far.
struct FlatPlateRun {
    solver::Turbulence model = solver::Turbulence::SpalartAllmaras;
    int finest = 7;
    int maxIterations = 4000;
    double tolerance = 1e-6;
};

struct FlatPlateResult {
    solver::SolverStatus status = solver::SolverStatus::Running;
    int iterations = 0;
    std::int32_t cells = 0;
    double cf = 0;     ///< at x = 0.97008 (linear between the wall faces around it)
    double yPlus = 0;  ///< of the first cell there
    double yPlusMin = 0, yPlusMax = 0;  ///< over the plate from x = 0.1
    double logLawError = 0;  ///< largest |u+ / (ln(y+) / 0.41 + 5) - 1| for 50 < y+ < 500 there
    int logLawPoints = 0;
    std::string message;
};

constexpr double kFlatPlateStation = 0.970084071;

/// The plate's solver, ready to iterate.
inline std::unique_ptr<solver::FlowSolver> flatPlateSolver(const FlatPlateRun& run) {
    using namespace solver;
    const double nu = 2e-7, U = 1.0;
    MesherSettings ms;
    const double dx0 = 1.0 / 3, dy0 = 0.125;
    ms.domain = Aabb{{-1.0 / 3, 0, 0}, {2.0, 1.0, dx0}};
    ms.cells = {7, 8, 1};
    ms.levels = 0;
    ms.planarAxis = 2;
    for (int level = run.finest; level >= 1; --level) {
        const double thickness = 8 * dy0 / (1 << run.finest) * (1 << (run.finest - level));
        ms.refine.push_back({Aabb{{-1.0, -1.0, -1.0}, {3.0, thickness, 1.0}}, level});
    }
    ms.patchNames = {"inlet", "outlet", "ahead", "top", "front", "back"};
    ms.patchTypes = {"patch", "patch", "symmetry", "symmetry", "symmetry", "symmetry"};
    ms.facePatches.push_back({"plate", "wall", YMin, Aabb{{0.0, 0, -1}, {3.0, 0, 2}}});
    FvMesh mesh = buildFvMesh(fluidRegion(buildOctreeMesh(emptyGeometry(), ms)));
    FlowSettings fs;
    fs.viscosity = nu;
    fs.model = run.model;
    fs.maxIterations = run.maxIterations;
    fs.tolerance = run.tolerance;
    fs.initialVelocity = {U, 0, 0};
    BoundaryCondition inlet = bc(BoundaryType::VelocityInlet, {U, 0, 0});
    inlet.turbulence.defaulted = false;
    inlet.turbulence.nuTilda = 3 * nu;
    // TMR: k = 9e-9 a^2 and omega = 1e-6 rho a^2 / mu at M = 0.2 (a = 5 U): mu_t / mu = 0.009.
    inlet.turbulence.k = 9e-9 * 25 * U * U;
    inlet.turbulence.omega = inlet.turbulence.k / (0.009 * nu);
    fs.boundary["inlet"] = inlet;
    fs.boundary["outlet"] = bc(BoundaryType::PressureOutlet);
    fs.boundary["top"] = bc(BoundaryType::Symmetry);
    fs.boundary["ahead"] = bc(BoundaryType::Symmetry);
    fs.boundary["front"] = bc(BoundaryType::Symmetry);
    fs.boundary["back"] = bc(BoundaryType::Symmetry);
    fs.boundary["plate"] = bc(BoundaryType::Wall);
    return std::make_unique<FlowSolver>(std::move(mesh), fs);
}

/// What the plate's solution gives at the station (status and iterations as the solver has them).
inline FlatPlateResult readFlatPlate(const solver::FlowSolver& solver) {
    using namespace solver;
    const double nu = solver.settings().viscosity, U = 1.0;
    FlatPlateResult out;
    out.status = solver.status();
    out.iterations = solver.iteration();
    out.message = solver.message();
    const FvMesh& m = solver.mesh();
    out.cells = m.cellCount;
    // The wall faces along the plate, in x, with their shear and first-cell y+.
    struct Station {
        double x, cf, yPlus, uTau;
        std::int32_t cell;
    };
    std::vector<Station> plate;
    const std::vector<WallFaceForce> forces = solver.wallFaceForces();
    for (const WallFaceForce& w : forces) {
        const FvMesh::BoundaryFace& bf = m.boundary[std::size_t(w.face)];
        const double tau = length(w.viscous) / length(bf.area);  // rho = 1
        const double uTau = solver.frictionVelocity()[std::size_t(w.face)];
        plate.push_back(
            {bf.centre.x, tau / (0.5 * U * U), uTau * bf.distance / nu, uTau, bf.owner});
    }
    std::sort(plate.begin(), plate.end(),
              [](const Station& a, const Station& b) { return a.x < b.x; });
    out.yPlusMin = 1e300;
    for (const Station& s : plate)
        if (s.x > 0.1) {
            out.yPlusMin = std::min(out.yPlusMin, s.yPlus);
            out.yPlusMax = std::max(out.yPlusMax, s.yPlus);
        }
    for (std::size_t i = 0; i + 1 < plate.size(); ++i)
        if (plate[i].x <= kFlatPlateStation && plate[i + 1].x > kFlatPlateStation) {
            const double t = (kFlatPlateStation - plate[i].x) / (plate[i + 1].x - plate[i].x);
            out.cf = (1 - t) * plate[i].cf + t * plate[i + 1].cf;
            out.yPlus = (1 - t) * plate[i].yPlus + t * plate[i + 1].yPlus;
            // The column of cells above the nearer face: u+ against the log law.
            const Station& s = t < 0.5 ? plate[i] : plate[i + 1];
            const double xColumn = m.centre[std::size_t(s.cell)].x;
            for (std::int32_t c = 0; c < m.cellCount; ++c) {
                const Vec3& x = m.centre[std::size_t(c)];
                if (std::fabs(x.x - xColumn) > 1e-9) continue;
                const double yPlus = x.y * s.uTau / nu,
                             uPlus = solver.velocity()[std::size_t(c)].x / s.uTau;
                if (yPlus < 50 || yPlus > 500) continue;
                const double law = std::log(yPlus) / 0.41 + 5.0;
                out.logLawError = std::max(out.logLawError, std::fabs(uPlus / law - 1));
                ++out.logLawPoints;
            }
            break;
        }
    return out;
}

inline FlatPlateResult tmrFlatPlate(const FlatPlateRun& run) {
    const std::unique_ptr<solver::FlowSolver> solver = flatPlateSolver(run);
    solver->solve();
    return readFlatPlate(*solver);
}

}  // namespace flowsculpt::test
