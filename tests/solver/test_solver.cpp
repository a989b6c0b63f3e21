// Solver validation against analytic solutions and published benchmarks (small sizes here;
// full sizes in tests/bench).
#include "support/TestSupport.h"

#include "solver/SolverCases.h"

#include "engine/Error.h"

#include <fstream>
#include <sstream>

using namespace flowsculpt;
using namespace flowsculpt::solver;

namespace {

/// Reads a validation CSV (comments '#', header row) into rows of strings.
std::vector<std::vector<std::string>> readCsv(const std::string& path) {
    std::ifstream in(path);
    REQUIRE(in.good());
    std::vector<std::vector<std::string>> rows;
    std::string line;
    bool header = true;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        if (header) { header = false; continue; }
        std::vector<std::string> cells;
        std::stringstream s(line);
        for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
        rows.push_back(cells);
    }
    return rows;
}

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
    FlowSettings fs;
    fs.viscosity = 1.0 / Re;
    fs.maxIterations = 6000;
    fs.tolerance = 1e-6;
    fs.boundary["lid"] = test::bc(BoundaryType::Wall, {1, 0, 0});
    fs.boundary["front"] = test::bc(BoundaryType::Symmetry);
    fs.boundary["back"] = test::bc(BoundaryType::Symmetry);
    FlowSolver solver(std::move(mesh), fs);
    const SolverStatus st = solver.solve();
    INFO("Re " << Re << " n " << n << ": " << solver.message() << " after " << solver.iteration() << " iterations");
    REQUIRE(st == SolverStatus::Converged);
    if (iterations) *iterations = solver.iteration();
    const auto& U = solver.velocity();
    const int col = Re == 100 ? 2 : 3;
    double sum = 0;
    int count = 0;
    // The table's end points are the boundary conditions (lid and walls), not solution values.
    for (const auto& row : readCsv(kValidation + "ghia1982_u_vertical_centerline.csv")) {
        const double y = std::stod(row[1]), ref = std::stod(row[std::size_t(col)]);
        if (y <= 0.0 || y >= 1.0) continue;
        const double u = test::bilinear(n, n, 0.5, y, solver.mesh(), [&](std::int32_t c) { return U[std::size_t(c)].x; });
        sum += (u - ref) * (u - ref);
        ++count;
    }
    for (const auto& row : readCsv(kValidation + "ghia1982_v_horizontal_centerline.csv")) {
        const double x = std::stod(row[1]), ref = std::stod(row[std::size_t(col)]);
        if (x <= 0.0 || x >= 1.0) continue;
        // The data file marks Re = 400, x = 0.9063 as a probable misprint in the paper: left out.
        if (Re == 400 && std::fabs(x - 0.9063) < 1e-6) continue;
        const double v = test::bilinear(n, n, x, 0.5, solver.mesh(), [&](std::int32_t c) { return U[std::size_t(c)].y; });
        sum += (v - ref) * (v - ref);
        ++count;
    }
    return std::sqrt(sum / count);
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
