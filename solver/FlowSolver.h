// FlowSculpt solver — steady incompressible Navier–Stokes, laminar or Reynolds-averaged
// (Spalart–Allmaras, k-omega SST, with the law of the wall at any y+), on the octree VolumeMesh:
// cell-centred collocated finite volumes, SIMPLEC pressure–velocity coupling with Rhie–Chow
// face fluxes, bounded second-order convection (linear upwind clipped to the neighbour range,
// as a deferred correction), second-order diffusion with over-relaxed non-orthogonal
// correction, pressure by AMG-preconditioned conjugate gradients. Immersed walls are cut cells
// (ImmersedWall.h): the shear comes from the cell's profile at the true wall distance and is
// moved along the wall to its face's centroid, where the midpoint rule integrates it; the wall
// pressure has the no-slip wall's normal gradient, dp/dn = -div_s(tau).
#pragma once

#include "solver/FlowFields.h"
#include "solver/FlowSettings.h"
#include "solver/coupling/PressureCorrection.h"
#include "solver/equations/MomentumEquation.h"
#include "solver/equations/TurbulenceModel.h"
#include "solver/fv/FvMesh.h"
#include "solver/post/Forces.h"
#include "solver/walls/WallDistance.h"
#include "solver/walls/WallTreatment.h"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace flowsculpt::solver {

/// The driver of the parts: SIMPLEC iterations of the momentum equation (equations/) and the
/// pressure correction (coupling/) on the finite-volume mesh (fv/) with its immersed walls
/// (walls/), and the forces and reports (post/).
class FlowSolver {
public:
    FlowSolver(FvMesh mesh, FlowSettings settings);
    ~FlowSolver();
    /// The parts hold references to the solver's own members: neither copied nor moved.
    FlowSolver(const FlowSolver&) = delete;
    FlowSolver& operator=(const FlowSolver&) = delete;

    /// Sets the initial fields (e.g. mapped from a previous solution), and the turbulence
    /// model's variables in the order of turbulenceVariables() where given. Sizes must match.
    void setFields(const std::vector<Vec3>& velocity, const std::vector<double>& pressure,
                   const std::vector<std::vector<double>>& turbulence = {});
    /// One SIMPLEC iteration. @return false once diverged (NaN or blow-up); see message().
    /// When the interrupt flag is raised between its stages, the iteration is abandoned with
    /// the fields as they were before it (not counted; interrupted() says so).
    bool iterate();
    /// Asked by iterate() between its stages (empty: never). The application answers yes
    /// when a new geometry waits, so the edit need not wait for a whole iteration on the old mesh.
    void setInterrupt(std::function<bool()> requested) { interrupt_ = std::move(requested); }
    bool interrupted() const { return interrupted_; }
    /// Caps the linear solves of the next `iterations` completed iterations at these numbers of
    /// momentum (BiCGStab) and pressure (CG) iterations. The application's first field after an
    /// edit is wanted soon rather than exact; the outer iterations after it converge as usual.
    void capInnerSolves(int iterations, int momentumIterations, int pressureIterations) {
        cappedIterations_ = iterations;
        momentumCap_ = momentumIterations;
        pressureCap_ = pressureIterations;
    }
    /// Iterates until converged, diverged or maxIterations; `onIteration` may return false to stop.
    SolverStatus solve(const std::function<bool(int, const Residuals&)>& onIteration = {});

    int iteration() const { return iteration_; }
    const Residuals& residuals() const { return residuals_; }
    const std::vector<Residuals>& history() const { return history_; }
    SolverStatus status() const { return status_; }
    const std::string& message() const { return message_; }

    const std::vector<Vec3>& velocity() const { return fields_.U; }
    /// Volume fluxes: per internal face (owner to neighbour) and per boundary face (outward),
    /// the ones the continuity equation balances (for equations that ride on the flow).
    const std::vector<double>& faceFlux() const { return fields_.flux; }
    const std::vector<double>& boundaryFlux() const { return fields_.boundaryFlux; }
    /// Pressure in Pa (density × kinematic pressure).
    std::vector<double> pressure() const;
    const FvMesh& mesh() const { return mesh_; }
    /// The turbulent viscosity per cell (zeros in laminar flow).
    const std::vector<double>& turbulentViscosity() const { return fields_.nut; }
    /// The turbulence model's variables ("nuTilda"; "k", "omega"; none in laminar flow).
    std::vector<NamedField> turbulenceVariables() const {
        return turbulence_ ? turbulence_->variables() : std::vector<NamedField>{};
    }
    /// Per cell, the distance to the nearest wall (turbulent flow; empty in laminar flow).
    const std::vector<double>& wallDistance() const { return wallDistance_; }
    /// Per boundary face: sqrt(tau_w / rho) at walls (the law of the wall's in turbulent flow).
    const std::vector<double>& frictionVelocity() const { return fields_.frictionVelocity; }
    const FlowSettings& settings() const { return settings_; }
    const SolverProfile& profile() const { return profile_; }

    std::vector<PatchFlow> patchFlows() const;
    /// The force on every wall face, in boundary-face order (patchFlows sums them per patch).
    std::vector<WallFaceForce> wallFaceForces() const;
    /// The shear, y+ and pressure at every wall face, in boundary-face order.
    std::vector<WallFaceState> wallFaceStates() const;
    /// Forces on all patches of wall type whose name is `patch` (pressure + viscous), N.
    Vec3 force(const std::string& patch) const;

private:
    /// The reports' view of the parts.
    FlowView view() const;

    FvMesh mesh_;
    FlowSettings settings_;
    BoundaryFaces boundary_;
    CellStencil stencil_;
    std::vector<double>
        fluidVolume_;  ///< per cell: its fluid part (FvMesh::fluidVolume), at least a tenth
    /// Per internal face: a cut cell on either side, so the face's centre is off the line
    /// between the cell centres (faceVelocity).
    std::vector<char> offCentreFace_;
    FlowFields fields_;
    WallTreatment walls_;
    MomentumEquation momentum_;
    PressureCorrection pressure_;
    std::vector<double> wallDistance_;  ///< per cell (turbulent flow)
    std::unique_ptr<TurbulenceModel> turbulence_;
    int iteration_ = 0;
    Residuals residuals_;
    std::vector<Residuals> history_;
    SolverStatus status_ = SolverStatus::Running;
    std::string message_;
    double referenceVelocity_ = 1;
    SolverProfile profile_;
    std::function<bool()> interrupt_;
    bool interrupted_ = false;
    int cappedIterations_ = 0, momentumCap_ = 0, pressureCap_ = 0;  ///< capInnerSolves
    std::vector<Vec3>
        savedU_;  ///< the velocity before the momentum solve (restored on an interrupt)
    std::vector<double> savedFlux_,
        savedBoundaryFlux_;  ///< the face fluxes before the pressure correction (likewise)
};

}  // namespace flowsculpt::solver
