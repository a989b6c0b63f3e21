#include "app/Figures.h"

namespace flowsculpt::app {

namespace {

nlohmann::json vec(const Vec3& v) { return {v.x, v.y, v.z}; }

/// The box face (0..5) a patch name is given to, or -1.
int boxFace(const MesherSettings& mesher, const std::string& name) {
    for (int f = 0; f < 6; ++f)
        if (mesher.patchNames[std::size_t(f)] == name) return f;
    return -1;
}

}  // namespace

FiguresOfMerit figuresOfMerit(const solver::FlowSolver& flow, const MesherSettings& mesher) {
    FiguresOfMerit out;
    out.patches = flow.patchFlows();
    const auto& boundary = flow.settings().boundary;
    auto typeOf = [&](const std::string& name) {
        const auto it = boundary.find(name);
        return it == boundary.end() ? solver::BoundaryType::Wall : it->second.type;
    };
    const solver::PatchFlow *inlet = nullptr, *outlet = nullptr;
    int inlets = 0, outlets = 0;
    for (const solver::PatchFlow& pf : out.patches) {
        if (pf.name == "wall") out.force = pf.pressureForce + pf.viscousForce;
        if (pf.massFlow == 0) continue;
        if (typeOf(pf.name) == solver::BoundaryType::VelocityInlet) {
            if (!inlet) inlet = &pf;
            ++inlets;
        } else if (typeOf(pf.name) == solver::BoundaryType::PressureOutlet) {
            if (!outlet) outlet = &pf;
            ++outlets;
        }
    }
    if (inlet) {
        const double rho = flow.settings().density;
        const Vec3& u = inlet->massAveragedVelocity;
        out.referenceInlet = inlet->name;
        out.dynamicPressure = 0.5 * rho * dot(u, u);
        out.referenceArea = inlet->area;
        const double qA = out.dynamicPressure * out.referenceArea;
        if (qA > 0) out.forceCoefficient = (1 / qA) * out.force;
    }
    // A cascade: one inlet and one outlet, each a whole box face across the periodic axis.
    if (inlet && outlet && inlets == 1 && outlets == 1 && !mesher.periodic.empty()) {
        const int in = boxFace(mesher, inlet->name), out2 = boxFace(mesher, outlet->name);
        const int pitch = mesher.periodic.front()[0] / 2;
        if (in >= 0 && out2 >= 0 && in / 2 == out2 / 2 && in / 2 != pitch) {
            out.axialAxis = in / 2;
            out.pitchAxis = pitch;
            out.cascade = solver::cascadeFigures(*inlet, *outlet, out.axialAxis, out.pitchAxis);
        }
    }
    return out;
}

nlohmann::json toJson(const FiguresOfMerit& f) {
    nlohmann::json j;
    j["force"] = vec(f.force);
    j["force_coefficient"] = vec(f.forceCoefficient);
    j["reference"] = {{"inlet", f.referenceInlet},
                      {"dynamic_pressure", f.dynamicPressure},
                      {"area", f.referenceArea}};
    if (f.cascade) {
        const char* axes = "xyz";
        j["cascade"] = {{"loss_coefficient", f.cascade->lossCoefficient},
                        {"inlet_angle", f.cascade->inletAngle},
                        {"exit_angle", f.cascade->exitAngle},
                        {"axial_axis", std::string(1, axes[f.axialAxis])},
                        {"pitch_axis", std::string(1, axes[f.pitchAxis])}};
    }
    return j;
}

}  // namespace flowsculpt::app
