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

/// A linear cascade's figures from its inlet and outlet patches (mass averages): the
/// total-pressure loss coefficient (p0,in - p0,out) / (p0,in - p_in) and the inflow and exit
/// flow angles, atan2(U_pitch, U_axial) in degrees.
struct CascadeFigures {
    double lossCoefficient = 0;
    double inletAngle = 0, exitAngle = 0;  ///< degrees
};
/// @param axial, pitch  the axes (0, 1, 2) of the axial and pitchwise directions
CascadeFigures cascadeFigures(const PatchFlow& inlet, const PatchFlow& outlet, int axial,
                              int pitch);

}  // namespace flowsculpt::solver
