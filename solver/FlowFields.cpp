#include "solver/FlowFields.h"

#include "engine/core/Error.h"

namespace flowsculpt::solver {

BoundaryFaces boundaryFaces(const FvMesh& mesh, const FlowSettings& settings) {
    const std::size_t nb = mesh.boundary.size();
    BoundaryFaces out;
    out.type.assign(nb, BoundaryType::Wall);
    out.velocity.assign(nb, Vec3{});
    out.pressure.assign(nb, 0.0);
    for (const auto& [name, bc] : settings.boundary)
        if (mesh.findPatch(name) < 0) {
            std::string names;
            for (const auto& p : mesh.patches) names += (names.empty() ? "" : ", ") + p.name;
            throw ConfigError("flow.boundary." + name, "flow.boundary." + name +
                                                           ": the mesh has no patch '" + name +
                                                           "' (patches: " + names + ")");
        }
    for (const auto& patch : mesh.patches) {
        auto it = settings.boundary.find(patch.name);
        BoundaryCondition bc;
        if (it != settings.boundary.end())
            bc = it->second;
        else if (patch.type == "symmetry")
            bc.type = BoundaryType::Symmetry;
        for (std::int32_t b : patch.faces) {
            out.type[std::size_t(b)] = bc.type;
            if (bc.velocity)
                out.velocity[std::size_t(b)] = bc.velocity(mesh.boundary[std::size_t(b)].centre);
            out.pressure[std::size_t(b)] = bc.pressure / settings.density;
            if (bc.type == BoundaryType::PressureOutlet) out.closed = false;
            if (!isFinite(out.velocity[std::size_t(b)]))
                throw ConfigError("flow.boundary." + patch.name,
                                  "flow.boundary." + patch.name +
                                      ": the velocity is not finite at a face centre");
        }
    }
    return out;
}

FlowFields initialFields(const FvMesh& mesh, const BoundaryFaces& boundary, const Vec3& velocity,
                         double nu) {
    const std::size_t n = std::size_t(mesh.cellCount), nf = mesh.internal.size(),
                      nb = mesh.boundary.size();
    FlowFields f;
    f.U.assign(n, velocity);
    f.p.assign(n, 0.0);
    f.flux.assign(nf, 0.0);
    f.interpolatedFlux.assign(nf, 0.0);
    f.boundaryFlux.assign(nb, 0.0);
    f.gradU.assign(3 * n, Vec3{0, 0, 0});
    f.gradP.assign(n, Vec3{});
    f.wallGradP.assign(n, Vec3{});
    f.nut.assign(n, 0.0);
    f.wallViscosity.assign(nb, nu);
    f.frictionVelocity.assign(nb, 0.0);
    f.wallStress.assign(nb, 1.0);
    for (std::size_t i = 0; i < nf; ++i)
        f.flux[i] = f.interpolatedFlux[i] = dot(velocity, mesh.internal[i].area);
    for (std::size_t b = 0; b < nb; ++b) {
        const BoundaryType t = boundary.type[b];
        if (t == BoundaryType::VelocityInlet || t == BoundaryType::Wall)
            f.boundaryFlux[b] = dot(boundary.velocity[b], mesh.boundary[b].area);
        else if (t == BoundaryType::PressureOutlet)
            f.boundaryFlux[b] = dot(velocity, mesh.boundary[b].area);
    }
    return f;
}

}  // namespace flowsculpt::solver
