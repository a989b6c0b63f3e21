// FlowSculpt — octree cut-Cartesian mesher: from the level set to a conformal polyhedral
// VolumeMesh (DESIGN.md, "Octree cut-Cartesian mesher").
//
// A uniform base grid over the domain box is refined level by level where the zero level set
// cuts a cell, with `buffer` cells of each level kept around the surface, plus user boxes;
// 2:1 balance across faces (also across periodic pairs) is then enforced bottom-up. Leaves
// are numbered in Morton order. Faces are generated from the finer (or, between equals, the
// lower-numbered) side with every hanging point of their edges, so a coarse face against four
// fine cells becomes four faces and there are no hanging nodes.
#pragma once

#include "engine/mesh/VolumeMesh.h"

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace flowsculpt {

class LevelSet;
class Progress;

struct RefinementBox {
    Aabb box;
    int level = 0;
};

/// Domain box faces, in this order everywhere: xmin, xmax, ymin, ymax, zmin, zmax.
enum BoxFace { XMin = 0, XMax, YMin, YMax, ZMin, ZMax };
const char* boxFaceName(int face);

/// A part of a box face as a patch of its own: the boundary faces of box face `face` whose
/// centre lies in `rectangle` (its extent along the face's normal is ignored) take it; later
/// entries win. A flat plate needs one (symmetry ahead of the leading edge, a wall after it).
struct FacePatch {
    std::string name;
    std::string type = "patch";  ///< as the box faces' types: patch, wall, symmetry
    int face = 0;                ///< BoxFace
    Aabb rectangle;
};

struct MesherSettings {
    Aabb domain;
    std::array<int, 3> cells{1, 1, 1};  ///< level-0 cells per axis
    int levels = 0;                     ///< finest level at the surface (boxes may ask for more)
    int buffer = 2;                     ///< cells of each level kept around the surface
    std::optional<Vec3> seed;           ///< a point in the fluid
    std::vector<RefinementBox> refine;
    std::array<std::string, 6> patchNames{"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};
    std::array<std::string, 6> patchTypes{"patch", "patch", "patch", "patch", "patch", "patch"};
    std::vector<std::array<int, 2>> periodic;  ///< pairs of opposite BoxFace values
    std::vector<FacePatch> facePatches;        ///< parts of box faces, in order (later wins)
    double memoryBudgetBytes = 0;              ///< 0: 75% of the machine's RAM
    /// Planar (2-D) meshes: the axis (0, 1, 2) that is never refined, with one base cell along
    /// it (a one-cell-thick slab refined as a quadtree); -1 for 3-D meshes.
    int planarAxis = -1;
    bool threaded = true;

    /// The finest level of the octree: `levels`, or a refinement box's level where higher.
    int finestLevel() const;
    /// Throws ConfigError naming the setting when something is impossible.
    void validate() const;
};

/// A fluid pocket not connected to the main fluid region: reported, not meshed.
struct VoidRegion {
    std::int64_t cells = 0;
    double volume = 0;
    Vec3 point;  ///< the centre of one of its cells
};

struct OctreeMesh {
    VolumeMesh mesh;                  ///< fluid and solid cells; fluid–solid faces are internal
    std::vector<std::uint8_t> level;  ///< per cell
    std::vector<std::uint8_t> solid;  ///< per cell: 1 in the solid zone
    std::vector<std::uint8_t> cut;    ///< per cell: 1 when the surface crosses it
    std::vector<float> distance;      ///< signed distance at the cell centre
    std::vector<VoidRegion> voids;
    std::vector<std::int64_t> cellsPerLevel;
    std::int64_t fluidCells = 0, solidCells = 0, cutCells = 0;
    std::uint64_t memoryEstimateBytes = 0;
    std::map<std::string, double> seconds;  ///< per stage

    /// Cell data for output: level, zone (0 fluid, 1 solid), cut, distance.
    std::vector<CellField> cellFields() const;
};

/// Bytes the mesher will need for these settings (an estimate from the surface area and the
/// refinement; made before any meshing work).
std::uint64_t estimateMeshMemory(const LevelSet& geometry, const MesherSettings& settings);
/// The cells that estimate counts (all of them, fluid and solid).
double estimateMeshCells(const LevelSet& geometry, const MesherSettings& settings);

/// The translations between periodic images: ± the period along each periodic pair's axis.
/// The mesher takes the solid as the union of the geometry and its images under these (a
/// staggered cascade blade is wider than its pitch and crosses the periodic faces); whatever
/// else samples the geometry (immersed walls, pictures) must do the same.
std::vector<Vec3> periodicShifts(const MesherSettings& settings);

/// Builds the mesh. @throws BudgetError when the estimate exceeds the budget (before any
/// large allocation), ConfigError for impossible settings (seed inside solid ...),
/// CancelledError when cancelled.
OctreeMesh buildOctreeMesh(const LevelSet& geometry, const MesherSettings& settings,
                           Progress* progress = nullptr);

/// The fluid zone alone, with the fluid–solid faces as patch "wall" (castellated walls).
/// @param fields receives the cell fields restricted to the fluid cells (may be null)
VolumeMesh fluidRegion(const OctreeMesh& mesh, std::vector<CellField>* fields = nullptr);

/// Bytes of physical memory on this machine.
std::uint64_t physicalMemoryBytes();

}  // namespace flowsculpt
