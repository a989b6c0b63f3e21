// Flow-solver benchmark (prints figures; asserts nothing).
//
//   bench_solver scaling [N ...]   3-D lid-driven cube on uniform N³ meshes (default 46, 80, 128:
//                                  about 100k, 500k and 2.1M cells): seconds per SIMPLEC
//                                  iteration (min over the timed ones), where the time goes,
//                                  and the memory traffic per cell it implies at the bandwidth
//                                  a triad measures in the same run.
//   bench_solver simplefoam [N]    the Re = 400 cavity (Ghia et al. 1982) on an N x N slab
//                                  (default 128), FlowSolver and OpenFOAM's simpleFoam on the
//                                  same mesh (our OpenFOAM export), each with its recommended
//                                  settings, at equal thread counts: seconds until each reaches
//                                  the same centreline accuracy at three levels (8, 4 and 2
//                                  times the larger asymptote), and the ratios.
//   bench_solver cylinder [L ...]  Schäfer–Turek 2D-1 (Re = 20) with the cylinder at refinement
//                                  levels L (default 5, the CI grid, and 6): cD, cL and Δp
//                                  against the reference and the 1996 bounds
//                                  (CHANNEL_OFFSET=k: the channel at L - k, default 2;
//                                  CYLINDER_SHIFTS=n: also with the cylinder moved by k/n of a
//                                  finest cell, k < n, and the spread over the n positions;
//                                  CYLINDER_SHIFT_Y=1: across the stream instead, k = 1..n:
//                                  the lift changes with y, and the whole cell's move (k = n,
//                                  the same cut pattern) gives that change without the noise);
//                                  CYLINDER_BUFFER=b cells of each level around it, default
//                                  24 at level 5 (the CI grid) and doubled per level above it,
//                                  halved below: the same 0.375 D around the surface at the
//                                  finest level on every grid, so the grids refine each other;
//                                  CYLINDER_TOLERANCE=t on the residuals, default 1e-8;
//                                  CYLINDER_PROFILE=1: the lift by sector of the surface,
//                                  and how well the wall cells' faces close).
//   bench_solver couette [L ...]   a fixed cylinder in exact Couette flow at levels L
//                                  (default 2 3 4): torque and velocity errors, and the wall
//                                  cells' closure (COUETTE_SHIFTS=n: n streamwise positions).
//   bench_solver                   all three (not couette).
#include "bench/FoamCase.h"
#include "engine/io/MeshIO.h"
#include "engine/mesh/OctreeMesher.h"
#include "solver/FlowSolver.h"
#include "solver/SolverCases.h"
#include "solver/fv/FvMesh.h"

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace flowsculpt;
using namespace flowsculpt::solver;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace flowsculpt::bench;

namespace {

const std::string kValidation = std::string(FLOWSCULPT_SOURCE_DIR) + "/tests/data/validation/";

double since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

/// STREAM-style triad a = b + s c over arrays far larger than the caches, with the threads
/// TBB has; bytes counted as 3 × 8 per element (no write-allocate), best of 5.
double triadBandwidth() {
    const std::size_t n = std::size_t(1) << 25;  // 256 MiB per array
    std::vector<double> a(n), b(n, 1.0), c(n, 2.0);
    double best = 1e300;
    for (int rep = 0; rep < 5; ++rep) {
        const auto t = Clock::now();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 16),
                          [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) a[i] = b[i] + 3.0 * c[i];
        });
        best = std::min(best, since(t));
    }
    return 24.0 * double(n) / best;
}

/// Heap bytes in use (the allocator keeps freed memory, so resident size would not tell).
std::size_t heapBytes() { return mallinfo2().uordblks; }

FvMesh cubeMesh(int n) {
    MesherSettings s;
    s.domain.min = {0, 0, 0};
    s.domain.max = {1, 1, 1};
    s.cells = {n, n, n};
    s.levels = 0;
    s.patchNames = {"left", "right", "bottom", "lid", "front", "back"};
    return buildFvMesh(fluidRegion(buildOctreeMesh(test::emptyGeometry(), s)));
}

void scaling(const std::vector<int>& sizes) {
    const double bandwidth = triadBandwidth();
    std::printf(
        "bench_solver scaling: 3-D lid-driven cube, Re = 100, SIMPLEC, %d threads\n",
        int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
    std::printf("  triad bandwidth        %.1f GB/s\n", bandwidth * 1e-9);
    std::printf("  %9s %10s %10s %9s %9s %9s %9s %9s %8s %8s %10s\n", "cells", "s/iter", "ns/cell",
                "grad", "assemble", "momentum", "pressure", "(AMG upd)", "U its", "p its",
                "bytes/cell");
    for (int n : sizes) {
        const std::size_t before = heapBytes();
        FvMesh mesh = cubeMesh(n);
        const std::int32_t cells = mesh.cellCount;
        FlowSettings fs;
        fs.viscosity = 1.0 / 100;
        fs.maxIterations = 1000000;
        fs.tolerance = 1e-30;
        fs.boundary["lid"] = test::bc(BoundaryType::Wall, {1, 0, 0});
        FlowSolver solver(std::move(mesh), fs);
        for (int i = 0; i < 3; ++i) solver.iterate();  // warm up: hierarchy, first touches
        const SolverProfile start = solver.profile();
        double best = 1e300;
        const int timed = n >= 100 ? 5 : 10;
        for (int i = 0; i < timed; ++i) {
            const auto t = Clock::now();
            solver.iterate();
            best = std::min(best, since(t));
        }
        const SolverProfile& end = solver.profile();
        const double total = end.total - start.total;
        auto share = [&](double a, double b) { return 100.0 * (a - b) / total; };
        std::printf(
            "  %9d %10.4f %10.1f %8.1f%% %8.1f%% %8.1f%% %8.1f%% %8.1f%% %8.1f %8.1f %10.0f\n",
            cells, best, best / cells * 1e9, share(end.gradients, start.gradients),
            share(end.assembly, start.assembly), share(end.momentum, start.momentum),
            share(end.pressure, start.pressure),
            share(end.pressurePreconditioner, start.pressurePreconditioner),
            double(end.momentumIterations - start.momentumIterations) / timed / 3,
            double(end.pressureIterations - start.pressureIterations) / timed,
            best * bandwidth / cells);
        std::printf("  %9s heap held by mesh + solver: %.0f bytes/cell\n", "",
                    double(heapBytes() - before) / cells);
        std::fflush(stdout);
    }
    std::printf(
        "  (bytes/cell: the traffic one iteration would move if it ran at the triad bandwidth "
        "throughout;\n"
        "   AMG upd: the part of the pressure column that refreshes the hierarchy's values;\n"
        "   U its per component and p its are the linear-solver iterations per SIMPLEC "
        "iteration)\n");
}

// ---- simpleFoam side by side ---------------------------------------------------------------

struct AccuracyTrace {
    std::vector<int> iteration;
    std::vector<double> seconds, rms;
    double finalRms() const { return rms.empty() ? 1e300 : rms.back(); }
    /// The first entry from which the RMS stays at or below `target` (-1: never).
    std::ptrdiff_t reaches(double target) const {
        for (std::size_t i = 0; i < rms.size(); ++i) {
            bool stays = true;
            for (std::size_t j = i; j < rms.size() && stays; ++j) stays = rms[j] <= target;
            if (stays) return std::ptrdiff_t(i);
        }
        return -1;
    }
};

/// The Re = 400 cavity on an n x n slab: FlowSolver and OpenFOAM's simpleFoam on the same mesh
/// (our OpenFOAM export), each with its own recommended settings, timed with the same
/// accounting, compared by the time each needs to reach the same centreline accuracy (RMS
/// against Ghia et al.) at several levels, none near either code's asymptote.
///   FlowSolver: its defaults (SIMPLEC, U relaxed 0.9, second order), wall-clock seconds of
///     the iterations (building the solver included; sampling the accuracy is not timed).
///   simpleFoam: the settings of its own pitzDaily tutorial (SIMPLE consistent, U 0.9, GAMG p
///     relTol 0.1, smoothSolver U relTol 0.1, Gauss linear gradients, bounded linearUpwind),
///     the slab 2-D with empty front and back patches,
///     run twice: once writing U every 5 iterations, for the accuracy trace (not timed), once
///     writing nothing until the end, for the time (its ExecutionTime at that iteration; a
///     reached target is seen up to 4 iterations late, which counts against it).
///   Threads: ours on one thread against simpleFoam serial; ours on every core against
///     simpleFoam on as many MPI ranks (decomposePar simple, mpirun).
void simpleFoamComparison(int n) {
    const double Re = 400;
    std::printf("bench_solver simplefoam: Re = %.0f lid-driven cavity, %d x %d slab, same mesh\n",
                Re, n, n);
    MesherSettings s = test::slab(0, 1, 0, 1, n, n, {"left", "right", "bottom", "lid"});
    const VolumeMesh volume = fluidRegion(buildOctreeMesh(test::emptyGeometry(), s));
    auto rmsOf = [&](const FvMesh& m, const std::vector<Vec3>& U) {
        return test::ghiaRms(kValidation, Re, [&](double x, double y, int component) {
            return test::bilinear(n, n, x, y, m, [&](std::int32_t c) {
                return component == 0 ? U[std::size_t(c)].x : U[std::size_t(c)].y;
            });
        });
    };
    auto runOurs = [&](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                                  std::size_t(threads));
        AccuracyTrace trace;
        FlowSettings fs = test::cavitySettings(Re);
        const auto t0 = Clock::now();
        FlowSolver solver(buildFvMesh(volume), fs);
        double clock = since(t0);
        while (solver.status() == SolverStatus::Running && solver.iteration() < fs.maxIterations) {
            const auto t = Clock::now();
            solver.iterate();
            clock += since(t);
            trace.iteration.push_back(solver.iteration());
            trace.seconds.push_back(clock);
            trace.rms.push_back(rmsOf(solver.mesh(), solver.velocity()));
        }
        std::printf("  FlowSolver (%d thread%s): %s after %d iterations, %.2f s, final RMS %.5f\n",
                    threads, threads > 1 ? "s" : "",
                    solver.status() == SolverStatus::Converged ? "converged" : "stopped",
                    solver.iteration(), clock, trace.finalRms());
        return trace;
    };
    const int threads =
        int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
    std::map<int, AccuracyTrace> ours;
    ours[1] = runOurs(1);
    if (threads > 1) ours[threads] = runOurs(threads);

    if (std::system("command -v simpleFoam >/dev/null 2>&1") != 0) {
        std::printf("  simpleFoam not installed: no comparison\n");
        return;
    }
    const fs::path work =
        fs::temp_directory_path() / ("flowsculpt-bench-simplefoam-" + std::to_string(getpid()));
    fs::remove_all(work);
    auto makeCase = [&](const fs::path& dir, int writeEvery) {
        writeOpenFoam((dir / "constant" / "polyMesh").string(), volume);
        // With symmetry planes at the front and back (as our solver has them) simpleFoam
        // needed several times the iterations (Ux residual 3.7e-4 against 7e-6 after 1000).
        makePatchesEmpty(dir, {"front", "back"});
        writeText(dir / "system" / "controlDict",
                  foamHeader("dictionary", "controlDict", "system") +
                      "application simpleFoam;\nstartFrom startTime;\nstartTime 0;\nstopAt "
                      "endTime;\nendTime 6000;\ndeltaT 1;\n"
                      "writeControl timeStep;\nwriteInterval " +
                      std::to_string(writeEvery) +
                      ";\npurgeWrite 0;\nwriteFormat ascii;\nwritePrecision 10;\n"
                      "writeCompression off;\ntimeFormat general;\nrunTimeModifiable false;\n");
        writeText(dir / "system" / "fvSchemes",
                  foamHeader("dictionary", "fvSchemes", "system") +
                      "ddtSchemes { default steadyState; }\ngradSchemes { default Gauss linear; }\n"
                      "divSchemes { default none; div(phi,U) bounded Gauss linearUpwind grad(U); "
                      "div((nuEff*dev2(T(grad(U))))) Gauss linear; }\n"
                      "laplacianSchemes { default Gauss linear corrected; }\ninterpolationSchemes "
                      "{ default linear; }\nsnGradSchemes { default corrected; }\n");
        writeText(dir / "system" / "fvSolution",
                  foamHeader("dictionary", "fvSolution", "system") +
                      "solvers\n{\n    p { solver GAMG; tolerance 1e-06; relTol 0.1; smoother "
                      "GaussSeidel; }\n"
                      "    U { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-05; "
                      "relTol 0.1; }\n}\n"
                      "SIMPLE\n{\n    nNonOrthogonalCorrectors 0;\n    consistent yes;\n    "
                      "pRefCell 0;\n    pRefValue 0;\n"
                      "    residualControl { p 1e-6; U 1e-6; }\n}\nrelaxationFactors { equations "
                      "{ U 0.9; \".*\" 0.9; } }\n");
        writeText(dir / "system" / "decomposeParDict",
                  foamHeader("dictionary", "decomposeParDict", "system") + "numberOfSubdomains " +
                      std::to_string(threads) + ";\nmethod simple;\ncoeffs { n (" +
                      std::to_string(threads) + " 1 1); delta 0.001; }\n");
        char nu[64];
        std::snprintf(nu, sizeof nu, "%.10g", 1.0 / Re);
        writeText(dir / "constant" / "transportProperties",
                  foamHeader("dictionary", "transportProperties", "constant") +
                      "transportModel Newtonian;\nnu " + nu + ";\n");
        writeText(dir / "constant" / "turbulenceProperties",
                  foamHeader("dictionary", "turbulenceProperties", "constant") +
                      "simulationType laminar;\n");
        writeText(
            dir / "0" / "U",
            foamHeader("volVectorField", "U", "0") +
                "dimensions [0 1 -1 0 0 0 0];\ninternalField uniform (0 0 0);\nboundaryField\n{\n"
                "    lid { type fixedValue; value uniform (1 0 0); }\n"
                "    \"(left|right|bottom)\" { type noSlip; }\n    \"(front|back)\" { type "
                "empty; }\n}\n");
        writeText(
            dir / "0" / "p",
            foamHeader("volScalarField", "p", "0") +
                "dimensions [0 2 -2 0 0 0 0];\ninternalField uniform 0;\nboundaryField\n{\n"
                "    \"(lid|left|right|bottom)\" { type zeroGradient; }\n    \"(front|back)\" "
                "{ type empty; }\n}\n");
    };
    const std::string env = "export WM_PROJECT_DIR=/usr/share/openfoam; ";
    // The accuracy trace: U written every 5 iterations.
    const int writeEvery = 5;
    const fs::path traced = work / "trace";
    makeCase(traced, writeEvery);
    if (std::system(("cd " + traced.string() + " && " + env + "simpleFoam > log 2>&1").c_str()) !=
        0) {
        std::printf("  simpleFoam failed; log in %s\n", (traced / "log").c_str());
        return;
    }
    const FvMesh foamMesh = buildFvMesh(readOpenFoam(traced.string()));  // the export's cell order
    AccuracyTrace foamTrace;
    for (const auto& [iteration, seconds] : foamExecutionTimes((traced / "log").string())) {
        const fs::path U = traced / std::to_string(iteration) / "U";
        if (!fs::exists(U)) continue;
        const std::vector<Vec3> u = readFoamVectors(U);
        if (std::int32_t(u.size()) != foamMesh.cellCount) continue;
        foamTrace.iteration.push_back(iteration);
        foamTrace.rms.push_back(rmsOf(foamMesh, u));
    }
    // The timed runs: nothing written until the end.
    std::map<int, std::map<int, double>> foamTimes;  // ranks -> iteration -> seconds
    for (int ranks : {1, threads}) {
        if (foamTimes.count(ranks)) continue;
        const fs::path timed = work / ("timed" + std::to_string(ranks));
        makeCase(timed, 100000);
        const std::string run =
            ranks == 1 ? "simpleFoam > log 2>&1"
                       : "decomposePar > log.decompose 2>&1 && mpirun --allow-run-as-root "
                         "--oversubscribe -x WM_PROJECT_DIR -np " +
                             std::to_string(ranks) + " simpleFoam -parallel > log 2>&1";
        if (std::system(("cd " + timed.string() + " && " + env + run).c_str()) != 0) {
            std::printf("  simpleFoam on %d rank(s) failed; log in %s\n", ranks,
                        (timed / "log").c_str());
            continue;
        }
        foamTimes[ranks] = foamExecutionTimes((timed / "log").string());
        std::printf(
            "  simpleFoam (%d rank%s): %d iterations, %.2f s (ExecutionTime, no writes), final "
            "RMS %.5f\n",
            ranks, ranks > 1 ? "s" : "", foamTimes[ranks].rbegin()->first,
            foamTimes[ranks].rbegin()->second, foamTrace.finalRms());
    }
    // Several accuracy levels, well above both asymptotes.
    const double asymptote = std::max(ours[1].finalRms(), foamTrace.finalRms());
    std::printf("  asymptotes (final RMS): FlowSolver %.5f, simpleFoam %.5f\n", ours[1].finalRms(),
                foamTrace.finalRms());
    for (const double factor : {8.0, 4.0, 2.0}) {
        const double target = factor * asymptote;
        const std::ptrdiff_t foamAt = foamTrace.reaches(target);
        for (const auto& [t, trace] : ours) {
            const std::ptrdiff_t oursAt = trace.reaches(target);
            const auto times = foamTimes.find(t);
            if (oursAt < 0 || foamAt < 0 || times == foamTimes.end()) continue;
            const int foamIteration = foamTrace.iteration[std::size_t(foamAt)];
            const auto it = times->second.lower_bound(foamIteration);
            if (it == times->second.end()) continue;
            std::printf(
                "  RMS <= %.5f (%.0fx the larger asymptote), %d thread(s)/rank(s): FlowSolver "
                "%.2f s (%d iterations), simpleFoam %.2f s (%d iterations): ratio %.2fx\n",
                target, factor, t, trace.seconds[std::size_t(oursAt)],
                trace.iteration[std::size_t(oursAt)], it->second, foamIteration,
                it->second / trace.seconds[std::size_t(oursAt)]);
        }
    }
    if (!std::getenv("KEEP")) fs::remove_all(work);
}

/// The fixed cylinder in exact Couette flow (test::fixedCylinderCouette) at these levels, over
/// streamwise shifts of a fraction of a cell (COUETTE_SHIFTS=n).
void couette(const std::vector<int>& levels) {
    std::printf("Fixed cylinder in Couette flow u_theta = A (r - R^2/r) (R 0.1, A 1, nu 0.01, Re = "
                "A R^2 / nu = 1), %d threads\n",
                tbb::info::default_concurrency());
    const int shifts =
        std::getenv("COUETTE_SHIFTS") ? std::max(1, std::atoi(std::getenv("COUETTE_SHIFTS"))) : 1;
    for (int level : levels)
        for (int k = 0; k < shifts; ++k) {
            const auto start = Clock::now();
            const test::CouetteResult r = test::fixedCylinderCouette(level, double(k) / shifts);
            std::printf(
                "  level %d, moved %.2f cell: %d cells, %s after %d iterations, %.1f s; torque "
                "%+.3f %% (pressure's share %+.3f %%), "
                "velocity RMS error %.3f %% of the RMS speed; closure %.1f deg rms, size %.3f\n",
                level, double(k) / shifts, r.cells, solver::statusName(r.status), r.iterations,
                since(start), 100 * r.torqueError, 100 * r.pressureShare, 100 * r.velocityError,
                r.closure.angleRms, r.closure.ratioMean);
        }
}

/// Schäfer–Turek 2D-1 at the given refinement levels (the channel two levels coarser unless
/// `channelOffset` says otherwise): cD, cL and Δp against the refined reference and the 1996
/// bounds (tests/data/validation/schaefer_turek_1996_cylinder_2d.csv).
void cylinder(const std::vector<int>& levels, int channelOffset) {
    struct Quantity {
        double lower = 0, upper = 0, reference = 0;
    };
    std::map<std::string, Quantity> ref;
    for (const auto& row :
         test::readCsvRows(std::string(FLOWSCULPT_SOURCE_DIR) +
                           "/tests/data/validation/schaefer_turek_1996_cylinder_2d.csv"))
        if (row[0] == "2D-1" && row.size() > 4)
            ref[row[1]] = {std::stod(row[2]), std::stod(row[3]),
                           row[4].empty() ? 0.0 : std::stod(row[4])};
    std::printf("Schäfer–Turek 2D-1 (Re = 20), %d threads; reference cD %.4f [%.2f, %.2f], cL %.5f "
                "[%.4f, %.4f], dp %.5f [%.4f, %.4f], La [%.4f, %.4f]\n",
                tbb::info::default_concurrency(), ref["cD"].reference, ref["cD"].lower,
                ref["cD"].upper, ref["cL"].reference, ref["cL"].lower, ref["cL"].upper,
                ref["dp"].reference, ref["dp"].lower, ref["dp"].upper, ref["La"].lower,
                ref["La"].upper);
    auto mark = [&](const char* name, double v) {
        const Quantity& q = ref[name];
        return v >= q.lower && v <= q.upper ? "in" : "out";
    };
    for (int level : levels) {
        const auto start = Clock::now();
        test::CylinderRun run;
        run.levels = level;
        run.channel = level - channelOffset;
        run.buffer = test::similarBuffer(level);  // the CI grid's finest layer on every grid
        if (const char* buffer = std::getenv("CYLINDER_BUFFER")) run.buffer = std::atoi(buffer);
        if (const char* tolerance = std::getenv("CYLINDER_TOLERANCE"))
            run.tolerance = std::atof(tolerance);
        const test::CylinderForces f = test::schaeferTurek(run);
        std::printf("  levels %d (channel %d, buffer %d, tolerance %.0e): %d cells, %s after %d "
                    "iterations, %.1f s\n",
                    level, run.channel, run.buffer, run.tolerance, f.cells,
                    solver::statusName(f.status), f.iterations, since(start));
        std::printf("    cD %.5f (%+.2f %%, %s; pressure %.5f, viscous %.5f; channel momentum "
                    "balance %.5f), cL %.6f (%+.2f %%, %s), "
                    "(pressure %.6f, viscous %.6f), dp %.5f (%+.2f %%, %s; front %.6f, rear %.6f; "
                    "the cells' fit: %.5f, %+.2f %%)\n",
                    f.cD, 100 * (f.cD / ref["cD"].reference - 1), mark("cD", f.cD), f.cDPressure,
                    f.cDViscous, f.cDBalance, f.cL, 100 * (f.cL / ref["cL"].reference - 1),
                    mark("cL", f.cL), f.cLPressure, f.cLViscous, f.dp,
                    100 * (f.dp / ref["dp"].reference - 1), mark("dp", f.dp), f.pFront, f.pRear,
                    f.dpFit, 100 * (f.dpFit / ref["dp"].reference - 1));
        std::printf("    through a box around the cylinder: cD %.5f (%+.2f %%), cL %.6f (%+.2f "
                    "%%); recirculation length %.5f (%s)\n",
                    f.cDBox, 100 * (f.cDBox / ref["cD"].reference - 1), f.cLBox,
                    100 * (f.cLBox / ref["cL"].reference - 1), f.recirculation,
                    f.recirculation >= ref["La"].lower && f.recirculation <= ref["La"].upper
                        ? "in"
                        : "out");
        // CYLINDER_PROFILE: where around the surface the lift comes from (30-degree sectors),
        // and how much of it the wall cells whose centre lies within a quarter cell of the
        // surface carry.
        auto profile = [](const test::CylinderForces& g) {
            if (!std::getenv("CYLINDER_PROFILE")) return;
            double sector[12][2] = {}, near[2] = {};
            int nearFaces = 0;
            for (const auto& w : g.wall) {
                const int k = std::clamp(int((w.angle + 180) / 30), 0, 11);
                sector[k][0] += w.pressure.y;
                sector[k][1] += w.viscous.y;
                if (w.distance < 0.25) near[0] += w.pressure.y, near[1] += w.viscous.y, ++nearFaces;
            }
            std::printf("      lift by sector (from -180 degrees, pressure/viscous):");
            for (int k = 0; k < 12; ++k) std::printf(" %+.5f/%+.5f", sector[k][0], sector[k][1]);
            std::printf(
                "\n      cells within h/4 of the surface: %d of %zu faces, lift %+.6f/%+.6f\n",
                nearFaces, g.wall.size(), near[0], near[1]);
            std::printf("      the wall cells' faces close (sum of their area vectors against the "
                        "wall's): %d cells, %.1f deg rms "
                        "(max %.1f) from the surface normal, magnitude %.3f of the wall area "
                        "(spread %.3f)\n",
                        g.closure.cells, g.closure.angleRms, g.closure.angleMax,
                        g.closure.ratioMean, g.closure.ratioSpread);
        };
        profile(f);
        // The same flow with the cylinder moved downstream by fractions of a finest cell: how
        // much of each figure is where the cells happen to cut the surface.
        const int shifts =
            std::getenv("CYLINDER_SHIFTS") ? std::atoi(std::getenv("CYLINDER_SHIFTS")) : 0;
        if (shifts < 2) continue;
        double lo[3] = {f.cD, f.cL, f.dp}, hi[3] = {f.cD, f.cL, f.dp};
        const bool across = std::getenv("CYLINDER_SHIFT_Y") != nullptr;
        for (int k = 1; k < shifts + (across ? 1 : 0); ++k) {
            const double step = (across ? 0.41 / 8 : 0.05) / (1 << level) * k / shifts;
            run.offset = across ? Vec3{0, step, 0} : Vec3{step, 0, 0};
            const test::CylinderForces g = test::schaeferTurek(run);
            std::printf("    moved %.6f: cD %.5f, cL %.6f (pressure %.6f, viscous %.6f), dp %.5f "
                        "(%s); box cD %.5f, cL %.6f\n",
                        step, g.cD, g.cL, g.cLPressure, g.cLViscous, g.dp,
                        solver::statusName(g.status), g.cDBox, g.cLBox);
            profile(g);
            const double v[3] = {g.cD, g.cL, g.dp};
            for (int i = 0; i < 3; ++i)
                lo[i] = std::min(lo[i], v[i]), hi[i] = std::max(hi[i], v[i]);
        }
        std::printf("    over %d positions: cD %.5f..%.5f (%+.2f..%+.2f %%), cL %.6f..%.6f "
                    "(%+.1f..%+.1f %%), dp %.5f..%.5f (%+.2f..%+.2f %%)\n",
                    shifts, lo[0], hi[0], 100 * (lo[0] / ref["cD"].reference - 1),
                    100 * (hi[0] / ref["cD"].reference - 1), lo[1], hi[1],
                    100 * (lo[1] / ref["cL"].reference - 1),
                    100 * (hi[1] / ref["cL"].reference - 1), lo[2], hi[2],
                    100 * (lo[2] / ref["dp"].reference - 1),
                    100 * (hi[2] / ref["dp"].reference - 1));
    }
}

}  // namespace

int main(int argc, char** argv) {
    mallopt(M_MMAP_MAX, 0);
    mallopt(M_TRIM_THRESHOLD, -1);
    const std::string mode = argc > 1 ? argv[1] : "all";
    std::vector<int> numbers;
    for (int i = 2; i < argc; ++i) numbers.push_back(std::atoi(argv[i]));
    if (mode == "scaling" || mode == "all")
        scaling(mode == "scaling" && !numbers.empty() ? numbers : std::vector<int>{46, 80, 128});
    if (mode == "simplefoam" || mode == "all")
        simpleFoamComparison(mode == "simplefoam" && !numbers.empty() ? numbers[0] : 128);
    // cylinder [LEVELS...]: CHANNEL_OFFSET=k refines the channel to LEVELS - k (default 2).
    const char* offset = std::getenv("CHANNEL_OFFSET");
    if (mode == "couette") couette(numbers.empty() ? std::vector<int>{2, 3, 4} : numbers);
    if (mode == "cylinder" || mode == "all")
        cylinder(mode == "cylinder" && !numbers.empty() ? numbers : std::vector<int>{5, 6},
                 offset ? std::atoi(offset) : 2);
    return 0;
}
