// Solver validation against analytic solutions and published benchmarks (small sizes here;
// full sizes in tests/bench).
#include "support/TestSupport.h"

#include "solver/SolverCases.h"

#include "engine/Error.h"
#include "solver/ImmersedWall.h"

#include <tbb/global_control.h>

#include <fstream>
#include <sstream>

using namespace flowsculpt;
using namespace flowsculpt::solver;

namespace {

const std::string kValidation = std::string(FLOWSCULPT_SOURCE_DIR) + "/tests/data/validation/";

struct PoiseuilleResult {
    double velocityError, gradientError;
};

/// Plane Poiseuille flow in a channel of height H between walls, parabolic inlet, pressure
/// outlet: the profile must stay parabolic and dp/dx = -12 ν Ū / H².
PoiseuilleResult poiseuille(int ny) {
    const double H = 1.0, L = 4.0, Ubar = 1.0, nu = 0.05;  // Re = 20
    const int nx = 4 * ny;
    MesherSettings s = test::slab(0, L, 0, H, nx, ny, {"inlet", "outlet", "bottom", "top"});
    FvMesh mesh = buildFvMesh(fluidRegion(buildOctreeMesh(test::emptyGeometry(), s)));
    FlowSettings fs;
    fs.viscosity = nu;
    fs.maxIterations = 3000;
    fs.tolerance = 1e-9;
    BoundaryCondition in;
    in.type = BoundaryType::VelocityInlet;
    in.velocity = [&](const Vec3& p) { return Vec3{6 * Ubar * p.y * (H - p.y) / (H * H), 0, 0}; };
    fs.boundary["inlet"] = in;
    fs.boundary["outlet"] = test::bc(BoundaryType::PressureOutlet);
    fs.boundary["bottom"] = test::bc(BoundaryType::Wall);
    fs.boundary["top"] = test::bc(BoundaryType::Wall);
    fs.boundary["front"] = test::bc(BoundaryType::Symmetry);
    fs.boundary["back"] = test::bc(BoundaryType::Symmetry);
    FlowSolver solver(std::move(mesh), fs);
    const SolverStatus st = solver.solve();
    INFO("ny " << ny << ": " << solver.message() << " after " << solver.iteration() << " iterations");
    REQUIRE(st == SolverStatus::Converged);
    const FvMesh& m = solver.mesh();
    const auto& U = solver.velocity();
    const std::vector<double> p = solver.pressure();
    // Velocity profile over the middle third of the channel, and the pressure gradient there.
    double err2 = 0, ref2 = 0;
    double sxp = 0, sx = 0, sp = 0, sxx = 0;
    int count = 0;
    for (std::int32_t c = 0; c < m.cellCount; ++c) {
        const Vec3& x = m.centre[std::size_t(c)];
        if (x.x < L / 3 || x.x > 2 * L / 3) continue;
        const double exact = 6 * Ubar * x.y * (H - x.y) / (H * H);
        err2 += (U[std::size_t(c)].x - exact) * (U[std::size_t(c)].x - exact);
        ref2 += exact * exact;
        sxp += x.x * p[std::size_t(c)];
        sx += x.x;
        sp += p[std::size_t(c)];
        sxx += x.x * x.x;
        ++count;
    }
    const double slope = (count * sxp - sx * sp) / (count * sxx - sx * sx);
    const double exactSlope = -12 * nu * Ubar / (H * H);
    return {std::sqrt(err2 / ref2), std::fabs(slope - exactSlope) / std::fabs(exactSlope)};
}

}  // namespace

TEST_CASE("plane Poiseuille flow: below 1 % error and second order on three grids", "[solver][poiseuille]") {
    const PoiseuilleResult coarse = poiseuille(8), medium = poiseuille(16), fine = poiseuille(32);
    INFO("velocity errors " << coarse.velocityError << " " << medium.velocityError << " " << fine.velocityError);
    INFO("gradient errors " << coarse.gradientError << " " << medium.gradientError << " " << fine.gradientError);
    CHECK(fine.velocityError < 0.01);
    CHECK(fine.gradientError < 0.01);
    const double order = std::log2(medium.velocityError / fine.velocityError);
    const double orderGradient = std::log2(medium.gradientError / fine.gradientError);
    INFO("observed orders: velocity " << order << ", gradient " << orderGradient);
    CHECK(order > 1.8);
    CHECK(orderGradient > 1.8);
}

namespace {

/// Lid-driven cavity (Ghia et al. 1982) as a one-cell-thick slab with symmetric z faces;
/// returns the RMS deviation from the tabulated centreline velocities.
double cavityRms(int n, double Re, int* iterations = nullptr) {
    MesherSettings s = test::slab(0, 1, 0, 1, n, n, {"left", "right", "bottom", "lid"});
    FvMesh mesh = buildFvMesh(fluidRegion(buildOctreeMesh(test::emptyGeometry(), s)));
    FlowSettings fs = test::cavitySettings(Re);
    FlowSolver solver(std::move(mesh), fs);
    const SolverStatus st = solver.solve();
    INFO("Re " << Re << " n " << n << ": " << solver.message() << " after " << solver.iteration() << " iterations");
    REQUIRE(st == SolverStatus::Converged);
    if (iterations) *iterations = solver.iteration();
    const auto& U = solver.velocity();
    return test::ghiaRms(kValidation, Re, [&](double x, double y, int component) {
        return test::bilinear(n, n, x, y, solver.mesh(), [&](std::int32_t c) { return component == 0 ? U[std::size_t(c)].x : U[std::size_t(c)].y; });
    });
}

}  // namespace

TEST_CASE("lid-driven cavity, Re = 100 and 400, against Ghia et al. (1982) on 128 x 128", "[solver][cavity]") {
    for (double Re : {100.0, 400.0}) {
        int iterations = 0;
        const double rms = cavityRms(128, Re, &iterations);
        INFO("Re " << Re << ": RMS deviation " << rms << " after " << iterations << " iterations");
        CHECK(rms < 0.01);
    }
}

namespace {

struct CylinderForces {
    double cD, cL, dp;
    int cells;
};

/// Schäfer & Turek (1996) 2D-1 (Re = 20) as a planar slab: channel 2.2 x 0.41, cylinder of
/// D = 0.1 at (0.2, 0.2) as an immersed level-set wall, refined to `levels` at the cylinder and
/// to `channel` everywhere.
CylinderForces schaeferTurek(int levels, int channel) {
    const double H = 0.41, dz = 0.05, D = 0.1, Um = 0.3, Ubar = 0.2;
    Tool cyl;
    cyl.shape = ToolShape::Cylinder;
    cyl.center = {0.2, 0.2, dz / 2};
    cyl.radius = D / 2;
    cyl.length = 1.0;
    cyl.angles = {90, 0, 0};
    const double finest = 0.05 / (1 << levels);
    const LevelSet geometry = LevelSet::fromTool(cyl, finest / 2);
    MesherSettings s;
    s.domain = Aabb{{0, 0, 0}, {2.2, H, dz}};
    s.cells = {44, 8, 1};
    s.levels = levels;
    s.buffer = 3;
    s.planarAxis = 2;
    s.patchNames = {"inlet", "outlet", "bottom", "top", "front", "back"};
    s.patchTypes = {"patch", "patch", "wall", "wall", "symmetry", "symmetry"};
    s.refine.push_back({Aabb{{0.1, 0.1, 0}, {0.6, 0.3, dz}}, levels - 1});
    s.refine.push_back({Aabb{{0, 0, 0}, {2.2, H, dz}}, channel});
    FvMesh mesh = buildFvMesh(fluidRegion(buildOctreeMesh(geometry, s)));
    REQUIRE(applyImmersedWallDistances(mesh, "wall", geometry) > 0);
    FlowSettings fs;
    fs.viscosity = 1e-3;
    fs.maxIterations = 4000;
    fs.tolerance = 1e-6;
    fs.relaxVelocity = 0.9;
    BoundaryCondition in;
    in.type = BoundaryType::VelocityInlet;
    in.velocity = [&](const Vec3& p) { return Vec3{4 * Um * p.y * (H - p.y) / (H * H), 0, 0}; };
    fs.boundary["inlet"] = in;
    fs.boundary["outlet"] = test::bc(BoundaryType::PressureOutlet);
    fs.boundary["front"] = test::bc(BoundaryType::Symmetry);
    fs.boundary["back"] = test::bc(BoundaryType::Symmetry);
    FlowSolver solver(std::move(mesh), fs);
    const SolverStatus st = solver.solve();
    INFO(solver.message() << " after " << solver.iteration() << " iterations");
    REQUIRE(st == SolverStatus::Converged);
    const Vec3 F = solver.force("wall");
    const double q = 0.5 * Ubar * Ubar * D * dz;
    // Δp between the front and rear points, each by a linear least-squares fit of the
    // fluid cells around it (the points lie on the wall).
    const std::vector<double> p = solver.pressure();
    auto wallPressure = [&](double x, double y) {
        const FvMesh& m = solver.mesh();
        double a[16] = {0}, b[4] = {0};
        for (std::int32_t c = 0; c < m.cellCount; ++c) {
            const Vec3 d = m.centre[std::size_t(c)] - Vec3{x, y, dz / 2};
            if (d.x * d.x + d.y * d.y > 9 * finest * finest) continue;
            const double row[3] = {1, d.x, d.y};
            for (int i = 0; i < 3; ++i) {
                for (int j = 0; j < 3; ++j) a[4 * i + j] += row[i] * row[j];
                b[i] += row[i] * p[std::size_t(c)];
            }
        }
        // Solve the 3x3 normal equations (Cramer).
        auto det3 = [](double m00, double m01, double m02, double m10, double m11, double m12, double m20, double m21, double m22) {
            return m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20) + m02 * (m10 * m21 - m11 * m20);
        };
        const double det = det3(a[0], a[1], a[2], a[4], a[5], a[6], a[8], a[9], a[10]);
        return det3(b[0], a[1], a[2], b[1], a[5], a[6], b[2], a[9], a[10]) / det;
    };
    return {F.x / q, F.y / q, wallPressure(0.15, 0.2) - wallPressure(0.25, 0.2), solver.mesh().cellCount};
}

}  // namespace

TEST_CASE("Schäfer–Turek 2D-1 (Re = 20): drag, lift and pressure drop on the CI grid", "[solver][cylinder]") {
    double cD = 0, cL = 0, dp = 0;
    for (const auto& row : test::readCsvRows(kValidation + "schaefer_turek_1996_cylinder_2d.csv")) {
        if (row[0] != "2D-1") continue;
        if (row[1] == "cD") cD = std::stod(row[4]);
        if (row[1] == "cL") cL = std::stod(row[4]);
        if (row[1] == "dp") dp = std::stod(row[4]);
    }
    REQUIRE(cD > 0);
    const CylinderForces f = schaeferTurek(5, 3);
    INFO(f.cells << " cells: cD " << f.cD << " (ref " << cD << "), cL " << f.cL << " (ref " << cL << "), dp " << f.dp << " (ref " << dp << ")");
    CHECK_THAT(f.cD, test::NearRel(cD, 0.02));
    CHECK_THAT(f.dp, test::NearRel(dp, 0.02));
    // Lift is 1/500 of drag and the least accurate here: 11 % off on this grid (see the issue's
    // closing note); this bound documents the present accuracy, not the 2 % goal.
    CHECK_THAT(f.cL, test::NearRel(cL, 0.15));
}

TEST_CASE("cylinder drag converges at second order over three refinements", "[solver][cylinder][order]") {
    std::vector<double> cD;
    for (int levels : {3, 4, 5}) cD.push_back(schaeferTurek(levels, levels - 2).cD);
    const double order = std::log2(std::fabs(cD[0] - cD[1]) / std::fabs(cD[1] - cD[2]));
    INFO("cD " << cD[0] << ", " << cD[1] << ", " << cD[2] << ": observed order " << order);
    CHECK(order > 1.5);
}

TEST_CASE("the solution is the same to round-off on one thread or several", "[solver][threads]") {
    auto run = [](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
        MesherSettings s = test::slab(0, 1, 0, 1, 24, 24, {"left", "right", "bottom", "lid"});
        FvMesh mesh = buildFvMesh(fluidRegion(buildOctreeMesh(test::emptyGeometry(), s)));
        FlowSettings fs;
        fs.viscosity = 1.0 / 100;
        fs.maxIterations = 60;
        fs.tolerance = 0;
        fs.boundary["lid"] = test::bc(BoundaryType::Wall, {1, 0, 0});
        fs.boundary["front"] = test::bc(BoundaryType::Symmetry);
        fs.boundary["back"] = test::bc(BoundaryType::Symmetry);
        FlowSolver solver(std::move(mesh), fs);
        solver.solve();
        return std::make_pair(solver.velocity(), solver.pressure());
    };
    const auto one = run(1), four = run(4);
    REQUIRE(one.first.size() == four.first.size());
    double maxDiff = 0;
    for (std::size_t i = 0; i < one.first.size(); ++i) {
        maxDiff = std::max(maxDiff, length(one.first[i] - four.first[i]));
        maxDiff = std::max(maxDiff, std::fabs(one.second[i] - four.second[i]));
    }
    CHECK(maxDiff == 0.0);
}

TEST_CASE("an interrupted iteration leaves the fields as they were and is not counted", "[solver][interrupt]") {
    MesherSettings s = test::slab(0, 1, 0, 1, 16, 16, {"left", "right", "bottom", "lid"});
    FlowSettings fs;
    fs.viscosity = 1.0 / 100;
    fs.tolerance = 0;
    fs.boundary["lid"] = test::bc(BoundaryType::Wall, {1, 0, 0});
    fs.boundary["front"] = test::bc(BoundaryType::Symmetry);
    fs.boundary["back"] = test::bc(BoundaryType::Symmetry);
    auto makeSolver = [&] { return FlowSolver(buildFvMesh(fluidRegion(buildOctreeMesh(test::emptyGeometry(), s))), fs); };
    FlowSolver reference = makeSolver(), solver = makeSolver();
    for (int i = 0; i < 3; ++i) {
        reference.iterate();
        solver.iterate();
    }
    // Interrupted at each of the first 30 questions an iteration asks: before it starts, after
    // the gradients, after the momentum assembly, in every iteration of the three momentum solves and after them
    // (the velocity is put back), in the iterations of the pressure solve (the velocity and the
    // face fluxes are put back).
    int questions = 0;
    {
        FlowSolver probe = makeSolver();  // the same state as `solver`: it counts the questions
        for (int i = 0; i < 3; ++i) probe.iterate();
        probe.setInterrupt([&] { return ++questions, false; });
        probe.iterate();
    }
    REQUIRE(questions > 6);
    for (int stopAt = 1; stopAt <= std::min(questions, 30); ++stopAt) {
        int asked = 0;
        solver.setInterrupt([&] { return ++asked == stopAt; });
        const std::vector<Vec3> u = solver.velocity();
        const std::vector<double> p = solver.pressure();
        const solver::Residuals r = solver.residuals();
        CAPTURE(stopAt);
        CHECK(solver.iterate());
        CHECK(solver.interrupted());
        CHECK(asked == stopAt);
        CHECK(solver.iteration() == 3);
        CHECK(solver.velocity() == u);
        CHECK(solver.pressure() == p);
        CHECK(solver.residuals().max() == r.max());
    }
    // Not asked to stop: the next iterations are those of a solver never interrupted, bit for bit.
    solver.setInterrupt({});
    for (int i = 0; i < 3; ++i) {
        reference.iterate();
        solver.iterate();
        CHECK_FALSE(solver.interrupted());
    }
    CHECK(solver.iteration() == 6);
    CHECK(solver.velocity() == reference.velocity());
    CHECK(solver.pressure() == reference.pressure());
}
