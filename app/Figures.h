// FlowSculpt — the figures of merit a designer reads off a flow: the force on the immersed
// geometry and its coefficient, mass flow, mean and total pressure per patch and, for a
// linear cascade, the total-pressure loss coefficient and the flow angles. report.json and
// the application's figures panel share them.
#pragma once

#include "engine/mesh/OctreeMesher.h"
#include "solver/FlowSolver.h"
#include "solver/post/Forces.h"

#include <nlohmann/json.hpp>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace flowsculpt::app {

struct FiguresOfMerit {
    Vec3 force;  ///< on the immersed geometry (patch "wall"), N
    /// force / (q A): q = rho |U|^2 / 2 of the reference inlet's mass-averaged velocity, A its
    /// area (a cascade's pitch times span). Zero without an inlet.
    Vec3 forceCoefficient;
    std::string referenceInlet;
    double dynamicPressure = 0, referenceArea = 0;
    std::vector<solver::PatchFlow> patches;
    /// A linear cascade (a periodic pair, an inlet and an outlet on box faces).
    std::optional<solver::CascadeFigures> cascade;
    int axialAxis = -1, pitchAxis = -1;
    /// A cascade's blade loading at mid-span: Cp = (p - p_in) / q of the immersed wall faces
    /// within a finest cell of that span, against (x - x_le) / (x_te - x_le) along the axial
    /// axis, sorted by it (both surfaces).
    double loadingSpan = 0;
    std::vector<std::array<double, 2>> bladeLoading;
};

/// The figures of the solver's current fields. @param mesher the box faces' patch names and
/// the periodic pairs (which make a case a cascade). @param walls the solver's
/// wallFaceStates() where the caller has them already (null: computed here)
FiguresOfMerit figuresOfMerit(const solver::FlowSolver& flow, const MesherSettings& mesher,
                              const std::vector<solver::WallFaceState>* walls = nullptr);

/// report.json's "figures".
nlohmann::json toJson(const FiguresOfMerit& f);

}  // namespace flowsculpt::app
