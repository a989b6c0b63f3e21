// FlowSculpt solver — the momentum equation: the transport equation of the velocity (K = 3)
// with the kinematic viscosity as its diffusivity (plus the turbulent one, with the stress's
// transposed part explicit), the pressure gradient as its source, the
// wall treatment's shear at walls, and the SIMPLEC coefficients the pressure correction takes
// from it (rAU = V / (a_P / alpha - H1), and V / (a_P / alpha) for the Rhie–Chow smoothing).
#pragma once

#include "solver/FlowFields.h"
#include "solver/equations/TransportEquation.h"
#include "solver/walls/WallTreatment.h"

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

namespace flowsculpt::solver {

class MomentumEquation {
public:
    /// @param fluidVolume per cell: the fluid part of its volume (cut cells), on which the
    ///        pressure gradient acts
    /// @param turbulent   FlowFields::nut adds to the viscosity
    MomentumEquation(const FvMesh& mesh, const CellStencil& stencil, const BoundaryFaces& boundary,
                     const WallTreatment& walls, const std::vector<double>& fluidVolume,
                     double viscosity, bool secondOrder, bool turbulent);

    /// Gradients of U (deferred correction, non-orthogonal diffusion) and of p, whose wall
    /// values follow the tangential part of the last completed iteration's gradient and, on
    /// immersed walls, the no-slip wall's normal gradient (-div_s(tau), by continuity).
    void gradients(FlowFields& f);

    /// The matrix and sources from the fields and the gradients of gradients(), relaxed by
    /// alpha, and the SIMPLEC coefficients.
    void assemble(const FlowFields& f, double alpha);

    /// Solves for U (the three components in lock step) from U as the start.
    /// @param maxIterations of BiCGStab
    /// @param stop          asked before every iteration; true leaves U as it was
    /// @param residual      the components' normalised residuals at the start values
    /// @param iterations    adds the linear iterations (all components)
    /// @return false when stopped
    bool solve(FlowFields& f, int maxIterations, const std::function<bool()>& stop,
               std::array<double, 3>& residual, std::int64_t& iterations);

    const std::vector<double>& rAU() const { return rAU_; }              ///< V / (a_P / alpha - H1)
    const std::vector<double>& rAUSimple() const { return rAUSimple_; }  ///< V / (a_P / alpha)

private:
    Vec3 boundaryVelocity(const FlowFields& f, std::size_t b) const;
    /// nu + nu_t on the internal faces (linear between the cells) and their diffusion.
    void effectiveViscosities(const FlowFields& f);
    /// div(nu_t grad U^T) into the sources.
    void addTransposedStress(const FlowFields& f);

    const FvMesh& mesh_;
    const CellStencil& stencil_;
    const BoundaryFaces& boundary_;
    const WallTreatment& walls_;
    const std::vector<double>& fluidVolume_;
    const double nu_;
    const bool secondOrder_, turbulent_;
    TransportEquation<3> equation_;
    std::vector<FaceCondition> condition_;  ///< per boundary face
    std::vector<double> faceDiffusion_;     ///< per internal face: nu |S|^2 / (d . S)
    std::vector<double> faceViscosity_;     ///< per internal face: nu + nu_t (turbulent flow)
    std::vector<Vec3> transposedFlux_;      ///< per internal face (work)
    std::vector<double> rAU_, rAUSimple_;
    std::vector<Vec3> boundaryVelocity_;  ///< per boundary face, for the velocity gradient (work)
    std::vector<Vec3> footTraction_;      ///< the walls' shear at their feet (work)
    std::vector<double>
        wallPressureRise_;  ///< per boundary face: p at the wall less its tangential extrapolation
    std::vector<double> work_, product_;  ///< the solve's interleaved velocity and A x
};

}  // namespace flowsculpt::solver
