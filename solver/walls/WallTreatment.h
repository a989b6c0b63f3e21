// FlowSculpt solver — the wall treatment: what a wall face gives the equations of its cell. A
// wall's diffusive flux is taken from the cell's profile along the wall normal at the true
// distance (immersed walls: from the level set), as an implicit coefficient and an explicit
// part. For momentum the shear is the linear profile less its quadratic term (bent by the
// tangential pressure gradient; without it exact Poiseuille flow is not a discrete solution),
// found at the foot of the cell's normal and moved along the wall to the face's centroid,
// where the midpoint rule integrates it; its divergence along the wall is the no-slip wall's
// normal pressure gradient, dp/dn = -div_s(tau). In turbulent flow the shear comes from the law
// of the wall at the cell's distance (valid at any y+; uPlus) as the viscosity the wall
// face sees, u_tau^2 d / |u_P|: the molecular one in the viscous sublayer, so the laminar wall
// is its limit and nothing switches as the first cell's y+ passes the buffer layer.
#pragma once

#include "solver/FlowFields.h"
#include "solver/fv/FvMesh.h"
#include "solver/fv/Loops.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace flowsculpt::solver {

class WallTreatment {
public:
    /// Builds, per immersed wall face, the least-squares gradient along the wall over the wall
    /// faces of the cells within two faces of its cell (see change()).
    WallTreatment(const FvMesh& mesh, const CellStencil& stencil, const BoundaryFaces& boundary);

    /// The implicit coefficient of a wall face's diffusive flux for diffusivity `gamma`:
    /// gamma times its shear area over its distance (flux = coefficient (value_P - value_wall)).
    static double coefficient(const FvMesh::BoundaryFace& bf, double gamma) {
        return gamma * bf.shearArea / std::max(bf.distance, 1e-30);
    }

    /// The value at the wall face's centre on the linear wall-normal profile through the cell
    /// (for the cell's gradient): an immersed wall lies at `distance` from the cell centre, not
    /// at the castellated face, whose centre may even be in the solid (a ghost value).
    template <typename T>
    static T faceValue(const FvMesh::BoundaryFace& bf, const T& wall, const T& cell) {
        const double faceHeight = dot(bf.centre - bf.wallPoint, bf.wallNormal);
        return wall + (faceHeight / std::max(bf.distance, 1e-30)) * (cell - wall);
    }

    /// The quadratic term of a wall's shear force (kinematic): next to a no-slip wall the
    /// profile is curved by the tangential pressure gradient (nu u'' = dp/ds), so the shear is
    /// the linear estimate nu du / d less this. The momentum equation and the reported forces
    /// share it.
    static Vec3 shearCurvature(const FvMesh::BoundaryFace& bf, const Vec3& gradP) {
        return 0.5 * bf.distance * bf.shearArea * tangential(gradP, bf.wallNormal);
    }

    /// The foot of the normal from the cell centre to the wall, where the cell's profile gives
    /// the shear.
    static Vec3 foot(const FvMesh::BoundaryFace& bf, const Vec3& cellCentre) {
        return cellCentre - bf.distance * bf.wallNormal;
    }

    /// The wall shear at each wall face's foot (kinematic traction: per unit of shear area),
    /// from the velocity and the pressure gradient; zero on other faces. The profile's
    /// curvature term is the viscous sublayer's: it fades as nu / wallViscosity where the wall
    /// function takes over.
    /// @param wallViscosity per boundary face (FlowFields::wallViscosity)
    void footTractions(double nu, const std::vector<double>& wallViscosity,
                       const std::vector<Vec3>& U, const std::vector<Vec3>& gradP,
                       std::vector<Vec3>& out) const;

    /// The law of the wall at any y+: the inner layer's velocity when the total stress is the
    /// wall's and the eddy viscosity that of the Spalart–Allmaras inner-layer solution,
    /// nu_t+ = kappa y+ fv1(kappa y+) (nu~+ = kappa y+ exactly there; kappa = 0.41, cv1 = 7.1):
    ///     u+(y+) = integral from 0 to y+ of dy / (1 + nu_t+(y)),
    /// u+ = y+ in the viscous sublayer, through the buffer layer, to ln(y+) / 0.41 + 5.03
    /// (within 0.1 of it from y+ = 30). It is the model's own law (Kalitzin, Medic, Iaccarino
    /// and Durbin, J. Comput. Phys. 204 (2005) 265–291, build wall functions so), and SST's
    /// inner layer comes close to it. Spalding's formula (1961), tried first, lies up to 0.5
    /// below it for 30 < y+ < 100: the plate's Cf came out 3-7 % high on those first cells.
    /// @return u+ for the local Reynolds number speed y / nu (= u+ y+)
    static double uPlus(double reynolds);
    static constexpr double kKarman = 0.41;
    /// The inner layer's eddy viscosity nu_t+ = kappa y+ fv1(kappa y+) (the law uPlus integrates).
    static double eddyViscosityPlus(double yPlus);

    /// The law of the wall's velocity slope at the cell centre over the linear profile's,
    /// (du/dy) / (u_P / d) = wallViscosity / (nu + nu_t,law(y+)): 1 in the viscous sublayer,
    /// about 0.15 at y+ = 100. A cut cell's face values for convection lie on the law's tangent
    /// through the cell, not on the straight line to the wall, which in the log layer is up to
    /// seven times too steep (Kalitzin and Iaccarino 2003: no linear interpolation through the log
    /// layer) and pumped a jet along immersed walls.
    /// With a pressure gradient (wallStress = 1 + beta) the law's slope is tau+ / (1 + nu_t+)
    /// at the cell, nu_t+ following the local stress.
    static double lawSlopeRatio(double nu, double wallViscosity, double frictionVelocity,
                                double distance, double wallStress = 1) {
        const double yPlus = frictionVelocity * distance / nu;
        return wallViscosity * wallStress /
               (nu * (1 + eddyViscosityPlus(yPlus * std::sqrt(wallStress))));
    }

    /// The law of the wall with a pressure gradient along the wall. The inner layer's total
    /// stress is not the wall's but grows with height, tau = tau_w + y dp/ds (its momentum
    /// balance without inertia), and its eddy viscosity follows the local stress, nu_t+ =
    /// kappa y+ sqrt(tau+) fv1 (a mixing length, which the Spalart–Allmaras inner layer reduces
    /// to: its nu~ balance holds S~ = sqrt(tau) / (kappa y)):
    ///     u+(y+) = integral from 0 to y+ of tau+(y) / (1 + nu_t+(y)) dy,
    ///     tau+(y) = 1 + beta y / y+,
    /// with beta = d (dp/ds) / u_tau^2 the stress the pressure gradient adds at the cell's height
    /// over the wall's (= p+ y+, p+ = nu (dp/ds) / u_tau^3). beta = 0 is uPlus's law; beta > 0
    /// (adverse) steepens the profile, so the same velocity gives less shear. Tabulated for
    /// beta in [kMinBeta, kMaxBeta], to which it is held: nearer separation the inner layer's
    /// balance without inertia no longer holds either.
    /// @param yPlus  u_tau d / nu
    /// @param beta   d (dp/ds) / u_tau^2
    static double uPlusWithPressureGradient(double yPlus, double beta);
    static constexpr double kMinBeta = -0.8, kMaxBeta = 4.0;

    /// The friction velocity the law with the pressure gradient gives for the tangential slip
    /// `slip` at distance `distance`: u_tau u+(u_tau d / nu, d dpds / u_tau^2) = slip, by the
    /// secant method from the law without it (uPlus).
    /// @param dpds  the kinematic pressure gradient along the slip's direction
    /// @param stress  receives the law's 1 + beta (held to the table's range)
    static double frictionVelocity(double slip, double distance, double nu, double dpds,
                                   double* stress = nullptr);

    /// Per wall face: the friction velocity from the cell's tangential slip at its distance and
    /// the kinematic pressure gradient along the slip (frictionVelocity), and the viscosity the
    /// wall's shear sees, u_tau^2 d / |slip| (the molecular one without slip). Other faces: nu
    /// and zero. The gradient along an immersed wall is the wall faces' least squares over the
    /// pressures of their cells (a cut cell's own gradient scatters from face to face with the
    /// cut, by 15 % in u_tau on the TMR bump); on plain walls it is the cell's, gradP.
    /// @param p      the kinematic pressure (empty, with gradP: no pressure gradient)
    /// @param gradP  its cell gradients
    /// @param wallStress  receives the law's 1 + beta per face (FlowFields::wallStress)
    void lawOfTheWall(double nu, const std::vector<Vec3>& U, const std::vector<double>& p,
                      const std::vector<Vec3>& gradP, std::vector<double>& wallViscosity,
                      std::vector<double>& frictionVelocity, std::vector<double>& wallStress) const;

    struct TractionChange {
        Vec3 shift;         ///< the tangential traction at the centroid less the foot's
        double divergence;  ///< of the traction along the wall: -dp/dn at the wall (kinematic)
    };
    /// The traction's change from face b's foot to its centroid, and its divergence along the
    /// wall, from the foot tractions of the nearby wall faces.
    TractionChange change(std::size_t b, const std::vector<Vec3>& footTraction) const;
    /// Face b has an along-wall gradient (an immersed wall face with wall neighbours).
    bool movesAlongWall(std::size_t b) const {
        return gradient_.start[b] != gradient_.start[b + 1];
    }

private:
    /// Per immersed wall face: grad f(b) = sum over k in [start[b], start[b+1]) of
    /// gradient[k] (f[face[k]] - f[b]), of what the nearby wall faces have at their feet.
    struct WallGradient {
        std::vector<std::int32_t> start, face;
        std::vector<Vec3> gradient;
    };
    const FvMesh& mesh_;
    const CellStencil& stencil_;
    const BoundaryFaces& boundary_;
    WallGradient gradient_;
};

}  // namespace flowsculpt::solver
