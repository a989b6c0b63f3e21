#include "solver/ImmersedWall.h"

#include "engine/LevelSet.h"

#include <algorithm>
#include <cmath>

namespace flowsculpt::solver {

std::size_t applyImmersedWallDistances(FvMesh& mesh, const std::string& patch, const LevelSet& geometry) {
    const int p = mesh.findPatch(patch);
    if (p < 0) return 0;
    const auto& faces = mesh.patches[std::size_t(p)].faces;
    std::vector<Vec3> centres(faces.size());
    for (std::size_t k = 0; k < faces.size(); ++k) centres[k] = mesh.centre[std::size_t(mesh.boundary[std::size_t(faces[k])].owner)];
    std::vector<float> phi, phiFace;
    std::vector<Vec3> grad, faceCentres(faces.size());
    for (std::size_t k = 0; k < faces.size(); ++k) faceCentres[k] = mesh.boundary[std::size_t(faces[k])].centre;
    geometry.signedDistances(centres, phi);
    geometry.signedDistances(faceCentres, phiFace);
    geometry.normals(centres, grad);
    std::size_t changed = 0;
    for (std::size_t k = 0; k < faces.size(); ++k) {
        FvMesh::BoundaryFace& b = mesh.boundary[std::size_t(faces[k])];
        const Vec3 n = normalized(b.area);  // from the fluid cell into the solid
        const double h = b.distance;        // to the castellated face
        const Vec3 ns = normalized(grad[k]);  // surface normal, into the fluid
        const double cosine = -dot(ns, n);
        if (!(phi[k] >= 0) || cosine <= 0 || length(grad[k]) == 0) continue;
        b.wallNormal = ns;
        b.distance = std::clamp(double(phi[k]), 0.02 * h, 2.0 * h);
        b.shearArea = length(b.area) * cosine;
        // The face's normal line through its centre meets the surface this far beyond the face
        // (negative: before it); the projected-area argument makes Σ p(wallPoint) S exact to
        // second order for the force.
        const double beyond = std::clamp(double(phiFace[k]) / cosine, -h, h);
        b.wallPoint = b.centre + n * beyond;
        ++changed;
    }
    return changed;
}

}  // namespace flowsculpt::solver
