// FlowSculpt solver — forces and reports: the force of the fluid on every wall face (pressure
// and viscous parts), and per patch its mass flow, mean pressure, area and force. The wall
// pressure force is what the wall cells' momentum equations leave to their walls, so the
// forces agree with the momentum balance of the whole domain.
#pragma once

#include "solver/FlowFields.h"
#include "solver/FlowSettings.h"
#include "solver/fv/FvMesh.h"
#include "solver/walls/WallTreatment.h"

#include <vector>

namespace flowsculpt::solver {

/// The parts of a flow solution the reports read.
struct FlowView {
    const FvMesh& mesh;
    const CellStencil& stencil;
    const BoundaryFaces& boundary;
    const FlowFields& fields;
    const WallTreatment& walls;
    const std::vector<double>& fluidVolume;  ///< per cell: its fluid (cut cells)
    double density, viscosity;
};

/// The kinematic pressure at boundary face b: prescribed at outlets, else extrapolated from
/// the cell (at walls to the wall itself).
double boundaryPressure(const FlowView& v, std::size_t b);

/// The kinematic pressure force cell c's walls exert, as its momentum equation has it.
Vec3 wallPressureForce(const FlowView& v, std::size_t c);

/// The force on every wall face, in boundary-face order.
std::vector<WallFaceForce> wallFaceForces(const FlowView& v);

/// The shear, y+ and pressure at every wall face, in boundary-face order.
std::vector<WallFaceState> wallFaceStates(const FlowView& v);

/// Per patch: mass flow, mean pressure, area and the force (walls' from wallFaceForces).
std::vector<PatchFlow> patchFlows(const FlowView& v);

}  // namespace flowsculpt::solver
