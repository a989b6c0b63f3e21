#include "solver/post/Forces.h"

#include <cmath>
#include <cstdint>

namespace flowsculpt::solver {

double boundaryPressure(const FlowView& v, std::size_t b) {
    const auto& bf = v.mesh.boundary[b];
    const std::size_t P = std::size_t(bf.owner);
    switch (v.boundary.type[b]) {
    case BoundaryType::PressureOutlet: return v.boundary.pressure[b];
    case BoundaryType::Wall:
        return v.fields.p[P] + dot(v.fields.gradP[P], bf.wallPoint - v.mesh.centre[P]);
    default: return v.fields.p[P] + dot(v.fields.gradP[P], bf.centre - v.mesh.centre[P]);
    }
}

Vec3 wallPressureForce(const FlowView& v, std::size_t c) {
    // The momentum equation gives the cell's fluid -grad(p) V (least squares); its faces other
    // than walls pass on the integral of p over them; the rest is what the walls exert.
    Vec3 others{0, 0, 0};
    for (std::int64_t k = v.stencil.start[c]; k < v.stencil.start[c + 1]; ++k) {
        const std::int32_t e = v.stencil.face[std::size_t(k)];
        const auto& f = v.mesh.internal[CellStencil::faceIndex(e)];
        const double pf = f.weight * v.fields.p[std::size_t(f.owner)] +
                          (1 - f.weight) * v.fields.p[std::size_t(f.neighbour)];
        others += (e >= 0 ? pf : -pf) * f.area;
    }
    for (std::int32_t j = v.stencil.boundaryStart[c]; j < v.stencil.boundaryStart[c + 1]; ++j) {
        const std::size_t b = std::size_t(v.stencil.boundary[std::size_t(j)]);
        if (v.boundary.type[b] != BoundaryType::Wall)
            others += boundaryPressure(v, b) * v.mesh.boundary[b].area;
    }
    return v.fields.gradP[c] * v.fluidVolume[c] - others;
}

namespace {
/// Per boundary face: the wall shear tau_w / rho at a wall face's centroid (the tangential
/// slip over the wall distance, less the profile's curvature, moved from the foot); zero off
/// walls. The forces and the wall states share it.
std::vector<Vec3> wallShears(const FlowView& v) {
    std::vector<Vec3> traction, shear(v.mesh.boundary.size(), Vec3{0, 0, 0});
    v.walls.footTractions(v.viscosity, v.fields.wallViscosity, v.fields.U, v.fields.gradP,
                          traction);
    for (std::size_t b = 0; b < shear.size(); ++b)
        if (v.boundary.type[b] == BoundaryType::Wall)
            shear[b] = traction[b] + v.walls.change(b, traction).shift;
    return shear;
}
}  // namespace

std::vector<WallFaceForce> wallFaceForces(const FlowView& v) {
    const double rho = v.density;
    // The pressure force on a wall is what the momentum equation has the wall exert on each
    // wall cell (wallPressureForce), shared among the cell's wall faces by area. Summing the
    // wall pressure extrapolated to the castellated faces instead gave forces the flow did not
    // feel: on the Schäfer–Turek cylinder the drag sat 0.6 % above the momentum balance of the
    // whole channel at every refinement, and the lift moved by half its value when the
    // cylinder moved by a fraction of a cell.
    std::vector<double> wallArea(std::size_t(v.mesh.cellCount), 0.0);
    for (std::size_t b = 0; b < v.mesh.boundary.size(); ++b)
        if (v.boundary.type[b] == BoundaryType::Wall)
            wallArea[std::size_t(v.mesh.boundary[b].owner)] += length(v.mesh.boundary[b].area);
    std::vector<Vec3> cellWallForce(std::size_t(v.mesh.cellCount), Vec3{0, 0, 0});
    for (std::size_t c = 0; c < wallArea.size(); ++c)
        if (wallArea[c] > 0) cellWallForce[c] = wallPressureForce(v, c);
    const std::vector<Vec3> shear = wallShears(v);
    std::vector<WallFaceForce> out;
    for (std::size_t b = 0; b < v.mesh.boundary.size(); ++b) {
        if (v.boundary.type[b] != BoundaryType::Wall) continue;
        const auto& bf = v.mesh.boundary[b];
        const std::size_t P = std::size_t(bf.owner);
        WallFaceForce w;
        w.face = std::int32_t(b);
        if (wallArea[P] > 0) w.pressure = rho * (length(bf.area) / wallArea[P]) * cellWallForce[P];
        w.viscous = rho * bf.shearArea * shear[b];
        out.push_back(w);
    }
    return out;
}

std::vector<WallFaceState> wallFaceStates(const FlowView& v) {
    const std::vector<Vec3> shear = wallShears(v);
    std::vector<WallFaceState> out;
    for (std::size_t b = 0; b < v.mesh.boundary.size(); ++b) {
        if (v.boundary.type[b] != BoundaryType::Wall) continue;
        WallFaceState w;
        w.face = std::int32_t(b);
        w.shear = shear[b];
        w.yPlus = std::sqrt(length(w.shear)) * v.mesh.boundary[b].distance / v.viscosity;
        w.pressure = v.density * boundaryPressure(v, b);
        out.push_back(w);
    }
    return out;
}

std::vector<PatchFlow> patchFlows(const FlowView& v) {
    std::vector<PatchFlow> out;
    const double rho = v.density;
    std::vector<std::int32_t> wallIndex(v.mesh.boundary.size(), -1);
    const std::vector<WallFaceForce> walls = wallFaceForces(v);
    for (std::size_t k = 0; k < walls.size(); ++k)
        wallIndex[std::size_t(walls[k].face)] = std::int32_t(k);
    for (const auto& patch : v.mesh.patches) {
        PatchFlow pf;
        pf.name = patch.name;
        double pA = 0, mass = 0, totalPressure = 0;
        Vec3 velocity{0, 0, 0};
        for (std::int32_t b : patch.faces) {
            const auto& bf = v.mesh.boundary[std::size_t(b)];
            const double area = length(bf.area);
            pf.massFlow += rho * v.fields.boundaryFlux[std::size_t(b)];
            // Face pressure: prescribed at outlets, else extrapolated from the cell (at walls to
            // the wall itself).
            const double pb = boundaryPressure(v, std::size_t(b));
            pA += pb * area;
            pf.area += area;
            const double flux = std::fabs(v.fields.boundaryFlux[std::size_t(b)]);
            if (flux > 0) {
                // The face's velocity: an inlet's prescribed one, else the cell's (outflow).
                const Vec3 u = v.boundary.type[std::size_t(b)] == BoundaryType::VelocityInlet
                                   ? v.boundary.velocity[std::size_t(b)]
                                   : v.fields.U[std::size_t(bf.owner)];
                mass += flux;
                velocity += flux * u;
                totalPressure += flux * (pb + 0.5 * dot(u, u));
            }
            if (wallIndex[std::size_t(b)] >= 0) {
                const WallFaceForce& w = walls[std::size_t(wallIndex[std::size_t(b)])];
                pf.pressureForce += w.pressure;
                pf.viscousForce += w.viscous;
            } else {
                pf.pressureForce += rho * pb * bf.area;
            }
        }
        pf.meanPressure = pf.area > 0 ? rho * pA / pf.area : 0;
        if (mass > 0) {
            pf.massAveragedVelocity = (1 / mass) * velocity;
            pf.massAveragedTotalPressure = rho * totalPressure / mass;
        }
        out.push_back(pf);
    }
    return out;
}

CascadeFigures cascadeFigures(const PatchFlow& inlet, const PatchFlow& outlet, int axial,
                              int pitch) {
    CascadeFigures out;
    const double degrees = 180 / 3.14159265358979323846;
    const Vec3 &ui = inlet.massAveragedVelocity, &uo = outlet.massAveragedVelocity;
    out.inletAngle = std::atan2(ui[pitch], ui[axial]) * degrees;
    out.exitAngle = std::atan2(uo[pitch], uo[axial]) * degrees;
    // The inlet's dynamic head from its own mass averages: p0 less its mean static pressure.
    const double head = inlet.massAveragedTotalPressure - inlet.meanPressure;
    out.lossCoefficient =
        head > 0 ? (inlet.massAveragedTotalPressure - outlet.massAveragedTotalPressure) / head : 0;
    return out;
}

}  // namespace flowsculpt::solver
