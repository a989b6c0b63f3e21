// FlowSculpt — the flow solver's memory, estimated before it allocates (as the mesher does), so
// a case too large for the machine is refused with the figure instead of swapping or being killed.
#pragma once

#include "solver/FlowSettings.h"

#include <cstdint>

namespace flowsculpt::solver {

/// Bytes the solver allocates for a fluid mesh: the finite-volume mesh, the fields and their
/// gradients, the momentum and pressure matrices with the multigrid hierarchy, and the
/// turbulence model's fields and matrices. Coefficients are peak resident-memory growth measured
/// on this code (box meshes of 65k to 262k cells, planar and 3-D; see SolverMemory.cpp).
/// @param cells fluid cells
/// @param faces all faces of the fluid mesh (internal and boundary)
/// @param model the turbulence model (each adds its own fields and equations)
std::uint64_t estimateSolverMemory(std::int64_t cells, std::int64_t faces, Turbulence model);

/// Refuses a solve that would not fit: the estimate on top of what the process holds already
/// must stay within `settings.memoryBudgetBytes` (0: 75 % of the machine's memory).
/// @throws BudgetError naming the estimate, the memory in use and the budget
void checkSolverMemory(std::int64_t cells, std::int64_t faces, const FlowSettings& settings);

/// The process's resident memory now (bytes; 0 where /proc is missing).
std::uint64_t residentMemoryBytes();

}  // namespace flowsculpt::solver
