// Turbulence benchmarks: the TMR cases on finer grids than the tests', with their figures.
//   bench_turbulence plate sa|sst [finest level] [every]
//   bench_turbulence tilted sa|sst|laminar [finest level] [buffer] [angle, degrees] [viscosity]
//     (laminar at viscosity 1e-4 compares with Blasius, Cf = 0.664 / sqrt(Re_x))
#include "solver/TurbulenceCases.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

using namespace flowsculpt;

int main(int argc, char** argv) {
    const std::string kase = argc > 1 ? argv[1] : "plate";
    const std::string model = argc > 2 ? argv[2] : "sa";
    test::FlatPlateRun run;
    run.model = model == "sst"       ? solver::Turbulence::KOmegaSST
                : model == "laminar" ? solver::Turbulence::Laminar
                                     : solver::Turbulence::SpalartAllmaras;
    if (argc > 3) run.finest = std::atoi(argv[3]);
    const int every = argc > 4 ? std::atoi(argv[4]) : 250;
    if (kase == "tilted") {
        test::TiltedPlateRun tilted;
        tilted.model = run.model;
        if (argc > 3) tilted.finest = std::atoi(argv[3]);
        if (argc > 4) tilted.buffer = std::atoi(argv[4]);
        if (argc > 5) tilted.angle = std::atof(argv[5]);
        if (argc > 6) tilted.viscosity = std::atof(argv[6]);
        const auto t0 = std::chrono::steady_clock::now();
        const test::TiltedPlateResult r = test::tiltedFlatPlate(tilted);
        const double ref =
            run.model == solver::Turbulence::KOmegaSST ? 0.0026909
            : run.model == solver::Turbulence::Laminar
                ? 0.664 / std::sqrt(test::kFlatPlateStation / tilted.viscosity)  // Blasius
                : 0.0027056;
        std::printf("tilted plate %s finest %d buffer %d: %d cells, %s after %d iterations "
                    "(%.1f s): Cf(0.97) %.7f (%+.2f %% of %.7f) from %d faces, y+ %.1f to %.1f "
                    "on the upper side\n",
                    model.c_str(), tilted.finest, tilted.buffer, r.cells,
                    solver::statusName(r.status), r.iterations,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                    r.cf, 100 * (r.cf / ref - 1), ref, r.faces, r.yPlusMin, r.yPlusMax);
        if (!r.message.empty()) std::printf("%s\n", r.message.c_str());
        return 0;
    }
    if (kase == "plate") {
        const auto t0 = std::chrono::steady_clock::now();
        auto solver = test::flatPlateSolver(run);
        std::printf("plate %s finest %d: %d cells\n", model.c_str(), run.finest,
                    solver->mesh().cellCount);
        solver->solve([&](int it, const solver::Residuals& r) {
            if (it % every == 0) {
                const test::FlatPlateResult p = test::readFlatPlate(*solver);
                std::printf(
                    "%6d  U %.2e %.2e  cont %.2e  nut %.2e k %.2e w %.2e  Cf %.6f  %.1f s\n", it,
                    r.ux, r.uy, r.continuity, r.nuTilda, r.k, r.omega, p.cf,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
            }
            return true;
        });
        const test::FlatPlateResult p = test::readFlatPlate(*solver);
        if (std::getenv("FS_COLUMN")) {
            const auto& m = solver->mesh();
            double best = 1e9, xc = 0;
            for (std::int32_t c = 0; c < m.cellCount; ++c)
                if (m.centre[c].y < 0.002 && std::fabs(m.centre[c].x - 0.97) < best)
                    best = std::fabs(m.centre[c].x - 0.97), xc = m.centre[c].x;
            double uTau = 0;
            for (const auto& w : solver->wallFaceForces())
                if (std::fabs(m.boundary[w.face].centre.x - xc) < 1e-9)
                    uTau = solver->frictionVelocity()[w.face];
            const double nu = 2e-7;
            for (std::int32_t c = 0; c < m.cellCount; ++c) {
                if (std::fabs(m.centre[c].x - xc) > 1e-9 || m.centre[c].y > 0.05) continue;
                const double y = m.centre[c].y;
                std::printf("y %.5f y+ %8.1f u+ %6.2f law %6.2f nut/(k ut y) %.3f", y,
                            y * uTau / nu, solver->velocity()[c].x / uTau,
                            std::log(y * uTau / nu) / 0.41 + 5,
                            solver->turbulentViscosity()[c] / (0.41 * uTau * y));
                const auto vars = solver->turbulenceVariables();
                if (vars.size() == 2)
                    std::printf(" k/klog %.3f w/wlog %.3f",
                                (*vars[0].values)[c] * 0.3 / (uTau * uTau),
                                (*vars[1].values)[c] * 0.3 * 0.41 * y / uTau);
                std::printf("\n");
            }
        }
        std::printf(
            "status %s after %d: Cf(0.97) %.7f (%+.2f %% of SA 0.0027056, %+.2f %% of SST-V "
            "0.0026909), y+ %.1f there (%.1f to %.1f), log law within %.2f %% (%d cells)\n",
            solver::statusName(p.status), p.iterations, p.cf, 100 * (p.cf / 0.0027056 - 1),
            100 * (p.cf / 0.0026909 - 1), p.yPlus, p.yPlusMin, p.yPlusMax, 100 * p.logLawError,
            p.logLawPoints);
    }
    return 0;
}
