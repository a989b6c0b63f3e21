// FlowSculpt — the one pipeline (DESIGN.md, "Layers"): case → geometry → octree mesh → fluid
// region, finite-volume mesh and immersed walls → solver → exports, in named stages. The `mesh`,
// `solve` and `run` commands and the application's flow worker all call these stages; each is
// a function of what the earlier ones made, so a caller keeps only what it needs.
//
//   readCase (Case.h)   read and check the whole case, screenshots included
//   buildCaseGeometry   the surface (or none) with the case's tools applied
//   meshDomain          the octree cut-Cartesian mesh of the domain box
//   buildFlowMesh       the fluid zone as finite volumes with the immersed walls' cut cells
//   makeFlowSolver      the solver on that mesh, with the case's physics
//   solveToConvergence  iterate, with a progress line
//   write...Files       exports; flowReport / meshReport for report.json
#pragma once

#include "app/Case.h"
#include "engine/mesh/OctreeMesher.h"
#include "solver/FlowSolver.h"
#include "solver/fv/FvMesh.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace flowsculpt {
class Document;
class LevelSet;
class Progress;
}  // namespace flowsculpt

namespace flowsculpt::app {

/// Stage "geometry": the case's surface with its tools applied; without [geometry], a solid
/// of the tools alone (none: an empty box).
std::shared_ptr<Document> buildCaseGeometry(const CaseFile& c, Progress* progress = nullptr);

/// Stage "mesh": the octree cut-Cartesian mesh of the domain around the geometry.
/// @throws ConfigError naming the setting (a seed in the solid ...), BudgetError, CancelledError
OctreeMesh meshDomain(const LevelSet& geometry, const MesherSettings& mesher,
                      Progress* progress = nullptr);

/// The fluid zone as the solver sees it.
struct FlowMesh {
    VolumeMesh fluid;                    ///< the fluid zone, walls as patch "wall" (exports)
    std::vector<CellField> fluidFields;  ///< the octree's cell data on it
    solver::FvMesh fv;                   ///< finite volumes, with the immersed walls' cut cells
    std::size_t immersedWallFaces = 0;   ///< castellated faces that took the immersed wall
    struct Seconds {
        double region = 0, fvMesh = 0, wallDistances = 0;
    } seconds;
};

/// Stage "walls": the fluid region, its finite-volume mesh and the immersed walls (the
/// geometry and its periodic images, as the mesher has them).
/// @param model       turbulent flow samples the immersed walls' law no closer than
///        solver::kNearestTurbulentWall
/// @param forExport keep the fluid zone and its cell data for the exports (the live flow
///        worker has no use for them)
/// @throws ConfigError (key "domain") when the mesh has no fluid cells
/// @throws BudgetError when the solver's memory estimate for it is over `flow`'s budget (checked
///         before the finite-volume mesh is built)
FlowMesh buildFlowMesh(const OctreeMesh& octree, const LevelSet& geometry,
                       const MesherSettings& mesher, const solver::FlowSettings& flow,
                       bool forExport = true);

/// Stage "setup": the solver on the finite-volume mesh (moved in).
/// @throws ConfigError naming the setting (a boundary condition for a patch the mesh lacks ...)
std::unique_ptr<solver::FlowSolver> makeFlowSolver(solver::FvMesh mesh,
                                                   const solver::FlowSettings& flow);

/// Stage "solve": iterates until converged, diverged or out of iterations; a progress line on
/// stderr unless `quiet`; `progress` may cancel.
solver::SolverStatus solveToConvergence(solver::FlowSolver& flow, bool quiet, Progress* progress);

/// Exports of the mesh: mesh.vtu (all cells, with the octree's cell data), the OpenFOAM case
/// and mesh.msh of `region` (the fluid, or all cells).
void writeMeshFiles(const std::filesystem::path& dir, const std::vector<std::string>& formats,
                    const OctreeMesh& octree, const VolumeMesh& region,
                    Progress* progress = nullptr);

/// Exports of the flow: fields.vtu (the octree's cell data, U and p on the fluid cells; in
/// turbulent flow also nut, the model's variables and wall_distance), walls.vtp, fields.pvd
/// and residuals.csv (the turbulence equations' residuals as further columns).
void writeFlowFiles(const std::filesystem::path& dir, const FlowMesh& mesh,
                    const solver::FlowSolver& flow);

/// walls.vtp: one polygon per wall face (box wall patches and the immersed walls' castellated
/// faces) with cell data wall_shear (tau_w / rho, m^2/s^2), y_plus, p (Pa) and patch (an index
/// into the field data patch_names).
void writeWallFiles(const std::filesystem::path& dir, const FlowMesh& mesh,
                    const solver::FlowSolver& flow);

/// report.json's flow part: iterations, status, residuals, forces and patches, cells, the
/// solver's profile; `seconds` are the stages' times.
nlohmann::json flowReport(const solver::FlowSolver& flow, const FlowMesh& mesh,
                          const nlohmann::json& seconds);

/// report.json's mesh part: cells, levels, faces, points, voids, patches, memory.
nlohmann::json meshReport(const OctreeMesh& octree);

}  // namespace flowsculpt::app
