// FlowSculpt solver — immersed walls: the castellated wall faces of the fluid mesh get the
// true distance from their cell centre to the zero level set (along the face normal), so the
// no-slip condition acts at the real surface (a linear, ghost-cell-like reconstruction,
// second order in the wall position) instead of at the staircase.
#pragma once

#include "solver/FvMesh.h"

#include <string>
#include <vector>

namespace flowsculpt {
class LevelSet;
}

namespace flowsculpt::solver {

/// Sets, on the faces of `patch`, the wall as the level set has it: the surface normal at the
/// cell, the distance from the cell centre to the surface along it, and the part of the face
/// area that projects onto the surface (|n_face · n_surface|), so shear acts tangentially to
/// the real wall over its real area (|n_face · n_surface| with the surface's normal where the
/// face's normal line meets it), divided by 1 - kappa d / 2 for the wall's curvature kappa; on
/// all faces of those cells, cut-cell apertures: the fluid area on each face's plane; and the
/// cells' fluid volumes in mesh.fluidVolume (see applyFaceApertures and fluidVolumes in the .cpp).
/// @param periodicShifts translations to the geometry's periodic images (the wall is the
///        nearest of the geometry and its images, as the mesher has it)
/// @return the number of faces changed
std::size_t applyImmersedWallDistances(FvMesh& mesh, const std::string& patch, const LevelSet& geometry,
                                       const std::vector<Vec3>& periodicShifts = {});

}  // namespace flowsculpt::solver
