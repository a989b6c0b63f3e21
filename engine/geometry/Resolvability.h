// FlowSculpt geometry — what a mesh of a given cell size can carry: at each vertex of a surface
// the local thickness of the solid behind it and the gap of fluid in front of it, measured
// along the vertex normal with rays. Parts thinner than two cells, and gaps narrower than two
// cells, are lost or closed by a cut-cell mesh of that size.
#pragma once

#include "engine/geometry/RayCaster.h"
#include "engine/geometry/TriMesh.h"

#include <vector>

namespace flowsculpt {

struct LocalSizes {
    /// Per vertex: the distance along -n to the next surface (the solid's thickness there) and
    /// along +n (the gap); `reach` where nothing is met within it.
    std::vector<float> thickness, gap;
};

/// @param mesh    the vertices to measure at (their normals from its triangles, area-weighted;
///                outward for a surface oriented outward)
/// @param caster  the whole surface (a chunk's rays meet the neighbouring chunks)
/// @param reach   rays go no further (a few cells: beyond, the mesh resolves it anyway)
/// @param offset  each ray starts this far off its vertex (to miss the vertex's own triangles)
LocalSizes localSizes(const TriMesh& mesh, const DynamicRayCaster& caster, double reach,
                      double offset);

/// The smaller of thickness and gap per vertex, in cells of size `cell`.
std::vector<float> cellsAcross(const LocalSizes& sizes, double cell);

}  // namespace flowsculpt
