// FlowSculpt solver — what the flow solver is told (boundary conditions by patch, physics,
// iteration controls) and what it reports (residuals, status, forces, profile).
#pragma once

#include "engine/core/Vec3.h"

#include <cstdint>
#include <functional>
#include <map>
#include <string>

namespace flowsculpt::solver {

enum class BoundaryType { VelocityInlet, PressureOutlet, Wall, Symmetry };
const char* toString(BoundaryType t);

/// The Reynolds-averaged model, or none.
enum class Turbulence { Laminar, SpalartAllmaras, KOmegaSST };
/// "laminar", "sa" or "sst" (the case file's words).
const char* toString(Turbulence m);

/// What an inlet brings in of the turbulence: an intensity and a viscosity ratio, or the
/// model's own variables where given (negative: not given).
struct InletTurbulence {
    double intensity = 0.01;     ///< u' / |U| (SST's k = 3/2 (I |U|)^2)
    double viscosityRatio = 10;  ///< nu_t / nu (SA's nu~ from it; SST's omega = k / nu_t)
    double nuTilda = -1, k = -1, omega = -1;
    bool defaulted = true;  ///< nothing given: the defaults (the report says so)
};

struct BoundaryCondition {
    BoundaryType type = BoundaryType::Wall;
    /// Inlet velocity, or the wall's own velocity (a moving lid); empty = zero.
    std::function<Vec3(const Vec3& point)> velocity;
    double pressure = 0;         ///< outlet, kinematic units × density
    InletTurbulence turbulence;  ///< inlets of turbulent flows
};

struct FlowSettings {
    double density = 1.0;
    double viscosity = 1e-3;  ///< kinematic
    int maxIterations = 2000;
    double tolerance = 1e-6;  ///< on the normalised residuals
    double relaxVelocity = 0.9;
    double relaxPressure = 1.0;    ///< SIMPLEC
    double relaxTurbulence = 0.7;  ///< the turbulence model's equations
    Turbulence model = Turbulence::Laminar;
    bool secondOrder = true;
    Vec3 initialVelocity;
    double memoryBudgetBytes = 0;  ///< the process's limit for a solve; 0: 75 % of the machine's
    /// By patch name; patches not listed are no-slip walls.
    std::map<std::string, BoundaryCondition> boundary;
};

struct Residuals {
    double ux = 1, uy = 1, uz = 1, continuity = 1;
    double nuTilda = 0, k = 0, omega = 0;  ///< the turbulence model's equations (0: not solved)
    double max() const;
};

struct PatchFlow {
    std::string name;
    double massFlow = 0;               ///< outward, kg/s
    double meanPressure = 0;           ///< area-weighted, Pa
    Vec3 pressureForce, viscousForce;  ///< on the patch (by the fluid)
    double area = 0;
    /// Weighted by the mass flux through each face (zero where nothing crosses, as on walls):
    /// the velocity and the total pressure p + rho |U|^2 / 2 (Pa).
    Vec3 massAveragedVelocity;
    double massAveragedTotalPressure = 0;
};

/// The force the fluid exerts on one wall face (N): pressure and viscous parts.
struct WallFaceForce {
    std::int32_t face = -1;  ///< index into FvMesh::boundary
    Vec3 pressure, viscous;
};

/// The flow at one wall face: what walls.vtp and the y+ figures show.
struct WallFaceState {
    std::int32_t face = -1;  ///< index into FvMesh::boundary
    Vec3 shear;              ///< tau_w / rho on the wall, m^2/s^2 (the force's direction)
    double yPlus = 0;        ///< the cell centre's u_tau d / nu, u_tau = sqrt(|tau_w| / rho)
    double pressure = 0;     ///< Pa, at the wall
};

enum class SolverStatus { Running, Converged, MaxIterations, Diverged };
/// "running", "converged", "max_iterations" or "diverged" (the report's words).
const char* statusName(SolverStatus s);

/// Where the time of the iterations so far went (seconds, and linear-solver iterations).
struct SolverProfile {
    double gradients = 0, assembly = 0, momentum = 0, pressure = 0, turbulence = 0, total = 0;
    double pressurePreconditioner =
        0;  ///< of `pressure`: building (first iteration) or updating the AMG hierarchy
    std::int64_t momentumIterations = 0, pressureIterations = 0;
};

}  // namespace flowsculpt::solver
