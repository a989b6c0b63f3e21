#include "solver/SolverMemory.h"

#include "engine/core/Error.h"
#include "engine/mesh/OctreeMesher.h"

#include <unistd.h>

#include <fstream>
#include <string>

namespace flowsculpt::solver {

namespace {
// Peak resident growth of `flowsculpt solve` over `flowsculpt mesh` of the same case, divided
// between cells and faces by a planar lid-driven cavity (256² and 512², 4.0 faces per cell) and
// a 3-D one (32³ and 64³, 3.05 faces per cell), this machine, release build: laminar 2.26 and
// 1.99 KiB per cell. Spalart–Allmaras adds 0.50–0.54 KiB per cell and SST 0.73–0.85 (their
// fields, gradients, wall data and matrices). Each figure is rounded up. The solver's own peak
// growth, measured in the test (memory test in test_solver.cpp, 65k cells), lies 6–24 % below.
constexpr double kBytesPerCell = 1150.0;
constexpr double kBytesPerFace = 290.0;
constexpr double kSaBytesPerCell = 550.0;
constexpr double kSstBytesPerCell = 870.0;

std::string mib(double bytes) { return std::to_string(std::int64_t(bytes / 1048576.0)) + " MiB"; }
}  // namespace

std::uint64_t estimateSolverMemory(std::int64_t cells, std::int64_t faces, Turbulence model) {
    double perCell = kBytesPerCell;
    if (model == Turbulence::SpalartAllmaras) perCell += kSaBytesPerCell;
    if (model == Turbulence::KOmegaSST) perCell += kSstBytesPerCell;
    return std::uint64_t(perCell * double(cells) + kBytesPerFace * double(faces));
}

std::uint64_t residentMemoryBytes() {
    std::ifstream in("/proc/self/statm");
    std::uint64_t size = 0, resident = 0;
    if (!(in >> size >> resident)) return 0;
    return resident * std::uint64_t(::sysconf(_SC_PAGESIZE));
}

void checkSolverMemory(std::int64_t cells, std::int64_t faces, const FlowSettings& settings) {
    const double budget = settings.memoryBudgetBytes > 0 ? settings.memoryBudgetBytes
                                                         : 0.75 * double(physicalMemoryBytes());
    const double need = double(estimateSolverMemory(cells, faces, settings.model));
    const double held = double(residentMemoryBytes());
    if (need + held > budget)
        throw BudgetError("the flow solver needs about " + mib(need) + " (estimate for " +
                          std::to_string(cells) + " cells and " + std::to_string(faces) +
                          " faces) on top of the " + mib(held) +
                          " in use, more than the budget of " + mib(budget) +
                          "; use fewer cells or levels, or raise [solver] memory_budget");
}

}  // namespace flowsculpt::solver
