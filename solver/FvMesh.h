// FlowSculpt solver — finite-volume geometry of a VolumeMesh: cell volumes and centres, face
// area vectors, interpolation weights, over-relaxed non-orthogonal decomposition, and the
// least-squares gradient operator. Cyclic patch pairs become internal couplings (with the
// translation between the halves), so the solver sees one face list.
#pragma once

#include "engine/VolumeMesh.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace flowsculpt::solver {

struct FvMesh {
    struct InternalFace {
        std::int32_t owner, neighbour;
        Vec3 area;      ///< S_f, from owner to neighbour
        Vec3 centre;    ///< on the owner's side (cyclic faces: the owner half)
        Vec3 delta;     ///< C_N - C_P (through the cyclic translation)
        double weight;  ///< owner weight of linear interpolation
        double coefficient;  ///< |S|² / (d · S): the orthogonal part of the face gradient
        Vec3 correction;     ///< k = S - Δ: non-orthogonal part (explicit)
    };
    struct BoundaryFace {
        std::int32_t owner;
        int patch;
        Vec3 area;       ///< outward
        Vec3 centre;
        double distance; ///< centre-to-wall distance along wallNormal (the face's own distance by default)
        Vec3 wallNormal; ///< unit normal of the wall, into the fluid (-S/|S| by default; the surface's for immersed walls)
        double shearArea; ///< area over which wall shear acts: |S| by default; an immersed wall's |S| / (1 - kappa d / 2) (curvature)
        Vec3 wallPoint;   ///< where wall pressure is taken: the face centre by default, an immersed wall's foot of the normal from the cell centre
        std::int64_t meshFace;  ///< index in the VolumeMesh
    };
    struct Patch {
        std::string name, type;  ///< type from the mesh (patch, wall, symmetry, cyclic)
        std::vector<std::int32_t> faces;  ///< indices into boundary
    };

    std::int32_t cellCount = 0;
    std::vector<double> volume;
    /// The fluid in each cell's control volume where an immersed wall cuts it, with the
    /// removed cut cells merged into it (set by applyImmersedWallDistances); empty: all of it.
    std::vector<double> fluidVolume;
    std::vector<Vec3> centre;
    std::vector<InternalFace> internal;
    std::vector<BoundaryFace> boundary;
    std::vector<Patch> patches;  ///< non-cyclic patches of the mesh (cyclic ones are coupled)
    /// Per cell: the faces it touches (index into internal, or ~index into boundary).
    std::vector<std::int64_t> cellFaceStart;
    std::vector<std::int64_t> cellFaces;
    /// Least squares: per cell the inverse of Σ w d dᵀ (row-major 3x3).
    std::vector<std::array<double, 9>> lsInverse;

    int findPatch(const std::string& name) const;
};

/// Builds the finite-volume geometry. Cyclic patches with a partner of the same size are
/// coupled face by face.
/// @throws Error when cyclic partners do not match
FvMesh buildFvMesh(const VolumeMesh& mesh);

/// An internal face between cells o and n with its interpolation weight and its over-relaxed
/// split into an orthogonal coefficient and a non-orthogonal correction.
/// @param shift translation that moves n next to o (cyclic couplings; zero otherwise)
FvMesh::InternalFace makeInternalFace(const FvMesh& m, std::int32_t o, std::int32_t n, const Vec3& area, const Vec3& centre,
                                      const Vec3& shift);

/// (Re)builds the cell-to-face lists and the least-squares matrices from the face lists, after
/// faces were added, merged or removed (the immersed walls' cut cells do that).
/// @throws Error when a cell's least-squares matrix is singular
void connectFaces(FvMesh& m);

/// Least-squares gradient of a cell field; `boundaryValue(b, component)` gives the value at
/// every boundary face b (for zero-gradient faces: the cell's own value, which is what a
/// zero normal gradient means at the face).
template <typename BoundaryValue>
void leastSquaresGradient(const FvMesh& m, const double* field, int stride, int component, BoundaryValue boundaryValue,
                          std::vector<Vec3>& gradient);

/// The gradients of a three-component field (interleaved: field[3 c + i]) in one pass over the
/// faces, each component with the bits leastSquaresGradient gives it.
template <typename BoundaryValue>
void leastSquaresGradient3(const FvMesh& m, const double* field, BoundaryValue boundaryValue, std::vector<Vec3> (&gradient)[3]);

}  // namespace flowsculpt::solver

#include "solver/FvMeshGradient.inl"
