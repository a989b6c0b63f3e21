// FlowSculpt solver — the state the flow solver's parts share: the boundary conditions face by
// face, and the fields SIMPLEC iterates (velocity, kinematic pressure, face fluxes, gradients).
#pragma once

#include "solver/FlowSettings.h"
#include "solver/fv/FvMesh.h"

#include <vector>

namespace flowsculpt::solver {

/// The boundary conditions of FlowSettings (by patch name) on every boundary face.
struct BoundaryFaces {
    std::vector<BoundaryType> type;  ///< patches without a condition are no-slip walls
    std::vector<Vec3> velocity;      ///< prescribed inlet or wall velocity at the face centre
    std::vector<double> pressure;    ///< kinematic outlet pressure
    bool closed = true;              ///< no pressure outlet: p is defined up to a constant
    bool is(std::size_t b, BoundaryType t) const { return type[b] == t; }
};

/// The conditions of `settings` on the faces of `mesh`.
/// @throws ConfigError (key "flow.boundary.<name>") for a condition on a patch the mesh lacks,
///         or a velocity that is not finite at a face centre
BoundaryFaces boundaryFaces(const FvMesh& mesh, const FlowSettings& settings);

/// The fields of the pressure–velocity coupling.
struct FlowFields {
    std::vector<Vec3> U;
    std::vector<double> p;                 ///< kinematic pressure
    std::vector<double> flux;              ///< internal faces, owner -> neighbour
    std::vector<double> interpolatedFlux;  ///< Ū·S of the previous iteration (Rhie–Chow)
    std::vector<double> boundaryFlux;      ///< boundary faces, outward
    std::vector<Vec3> gradU;               ///< gradU[3 c + i]: of component i (last assembly)
    std::vector<Vec3> gradP;               ///< of the last momentum assembly
    std::vector<Vec3> wallGradP;  ///< gradP of the last completed iteration (the wall values)
    /// Per cell: the turbulent viscosity (zero in laminar flow), which momentum's diffusion adds
    /// to the molecular one.
    std::vector<double> nut;
    /// Per boundary face: the viscosity a wall's shear sees over its distance (the molecular
    /// one in laminar flow; the law of the wall's u_tau^2 d / |u_P| in turbulent flow), and
    /// the friction velocity sqrt(tau_w / rho) (0 off walls).
    std::vector<double> wallViscosity, frictionVelocity;
    /// Per boundary face: the law of the wall's total stress at the cell's height over the
    /// wall's, 1 + beta (WallTreatment::uPlusWithPressureGradient; 1 off walls and without a
    /// pressure gradient along the wall).
    std::vector<double> wallStress;
};

/// Uniform `velocity`, zero pressure, the fluxes that go with them (prescribed at inlets and
/// walls), no turbulent viscosity, the molecular viscosity `nu` at the walls.
FlowFields initialFields(const FvMesh& mesh, const BoundaryFaces& boundary, const Vec3& velocity,
                         double nu);

}  // namespace flowsculpt::solver
