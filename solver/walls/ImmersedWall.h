// FlowSculpt solver — immersed walls as cut cells: the cells whose centre is fluid keep their
// place and take the fluid of the removed cut cells behind their castellated faces, so each
// control volume is a cell's fluid with faces that close around it (the fluid area on every
// face plane, at its centroid) and one wall face at the level set's surface, whose area vector
// is what closes them. The no-slip condition acts at the real surface, along its normal, at the
// true distance from the cell centre (a linear profile bent by the wall's curvature and the
// tangential pressure gradient).
#pragma once

#include "solver/fv/FvMesh.h"

#include <string>
#include <vector>

namespace flowsculpt {
class LevelSet;
}

namespace flowsculpt::solver {

/// Laminar flow: the wall treatment is exact for a linear profile at any distance, so the
/// cells keep their true distances down to 1 % of a cell.
constexpr double kNearestLaminarWall = 0.02;
/// Turbulent flow: the wall law samples a cell's velocity no closer than 15 % of the cell to
/// the wall. A cell centred on the surface holds mostly its far side's fluid, not the velocity
/// a few viscous lengths off the wall, and its traction nu u / d from d -> 0 drove the explicit
/// wall terms (the shear's change along the wall, the wall's pressure rise) unstable: the demo
/// blade at a chord Reynolds number of 5e5 diverged after 97 iterations at cells 0.02
/// half-cells off its suction side; with 0.3 it converges (0.1 was not enough).
constexpr double kNearestTurbulentWall = 0.3;

/// Turns the castellated faces of `patch` into cut cells (see above): apertures and centroids
/// on the wall cells' faces from the level set's quadratic surface model, the removed cut
/// cells' fluid merged into the wall cell whose face into it is the most open (new faces where
/// a merged cell meets another cell), mesh.fluidVolume for the wall cells, and per wall cell
/// one wall face: its area vector minus the sum of the cell's other faces, its normal the
/// surface's at the cell centre, its distance the cell centre's from the surface, its centre
/// and wall point the centroid of the cell's piece of the surface, and a shear area of that
/// face's size divided by 1 - kappa d / 2 for the wall's curvature kappa.
/// The mesh's face lists and least-squares matrices are rebuilt.
/// @param periodicShifts translations to the geometry's periodic images (the wall is the
///        nearest of the geometry and its images, as the mesher has it)
/// @param nearestWall the smallest distance a wall cell's centre is given, in half-cells along
///        the wall normal's dominant axis: kNearestLaminarWall keeps the true distances of
///        cells centred nearly on the surface; turbulent flow wants kNearestTurbulentWall
/// @return the number of castellated faces that took the immersed wall
std::size_t applyImmersedWallDistances(FvMesh& mesh, const std::string& patch,
                                       const LevelSet& geometry,
                                       const std::vector<Vec3>& periodicShifts = {},
                                       double nearestWall = kNearestLaminarWall);

}  // namespace flowsculpt::solver
