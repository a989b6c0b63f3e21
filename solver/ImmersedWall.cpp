#include "solver/ImmersedWall.h"

#include "engine/LevelSet.h"

#include <algorithm>
#include <cmath>

namespace flowsculpt::solver {

std::size_t applyImmersedWallDistances(FvMesh& mesh, const std::string& patch, const LevelSet& geometry, const std::vector<Vec3>& periodicShifts) {
    const int p = mesh.findPatch(patch);
    if (p < 0) return 0;
    const auto& faces = mesh.patches[std::size_t(p)].faces;
    std::vector<Vec3> centres(faces.size()), faceCentres(faces.size());
    for (std::size_t k = 0; k < faces.size(); ++k) {
        centres[k] = mesh.centre[std::size_t(mesh.boundary[std::size_t(faces[k])].owner)];
        faceCentres[k] = mesh.boundary[std::size_t(faces[k])].centre;
    }
    // The solid is the union of the geometry and its periodic images: the distance is the
    // smallest over them, the normal that of the nearest.
    std::vector<float> phi, phiFace;
    geometry.signedDistances(centres, phi);
    geometry.signedDistances(faceCentres, phiFace);
    std::vector<Vec3> nearest(faces.size(), Vec3{0, 0, 0});
    // An image can only be nearer where the shifted point falls in the level set's band box:
    // outside it the sample reads +halfWidth, which no sample exceeds. Only those few points
    // (near the periodic boundaries) are queried again.
    const Aabb band = geometry.bandBounds();
    for (const Vec3& shift : periodicShifts) {
        std::vector<std::size_t> near;
        std::vector<Vec3> moved, movedFaces;
        for (std::size_t k = 0; k < faces.size(); ++k)
            if (band.contains(centres[k] + shift) || band.contains(faceCentres[k] + shift)) {
                near.push_back(k);
                moved.push_back(centres[k] + shift);
                movedFaces.push_back(faceCentres[k] + shift);
            }
        if (near.empty()) continue;
        std::vector<float> e, eFace;
        geometry.signedDistances(moved, e);
        geometry.signedDistances(movedFaces, eFace);
        for (std::size_t j = 0; j < near.size(); ++j) {
            const std::size_t k = near[j];
            if (e[j] < phi[k]) { phi[k] = e[j]; nearest[k] = shift; }
            phiFace[k] = std::min(phiFace[k], eFace[j]);
        }
    }
    std::vector<Vec3> where = centres;
    for (std::size_t k = 0; k < faces.size(); ++k) where[k] += nearest[k];
    std::vector<Vec3> grad;
    geometry.normals(where, grad);
    const double saturated = 0.999 * geometry.halfWidth();
    std::size_t changed = 0;
    for (std::size_t k = 0; k < faces.size(); ++k) {
        FvMesh::BoundaryFace& b = mesh.boundary[std::size_t(faces[k])];
        const Vec3 n = normalized(b.area);  // from the fluid cell into the solid
        const double h = b.distance;        // to the castellated face
        const Vec3 ns = normalized(grad[k]);  // surface normal, into the fluid
        const double cosine = -dot(ns, n);
        // A centre at the band's edge reads the saturated +halfWidth, not its distance: such a
        // face keeps the castellated wall (a level set finer than the mesh needs a wider band).
        if (!(phi[k] >= 0) || !(phi[k] < saturated) || cosine <= 0 || length(grad[k]) == 0) continue;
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
