// FlowSculpt morph — a last pass on the worst face skewness (checkMesh's measure), after the
// springs and the ΔRPI optimiser: the paper's optimiser works on RPI and warpage, while a
// finite-volume solver downstream also suffers from skew faces (the cell-centre line missing
// the face centre). The free nodes of the cells beside the worst faces are moved, one at a
// time, towards their neighbours' average or along their edges, where that lowers the worst
// skewness among the faces of their cells — and only where no cell comes out inverted, above
// the mesh's current worst ΔRPI, warpage or non-orthogonality, so the other measures of the
// worst cell do not get worse.
#pragma once

#include "engine/Progress.h"
#include "engine/VolumeMesh.h"
#include "morph/CellShapes.h"
#include "morph/Quality.h"

#include <vector>

namespace flowsculpt::morph {

struct SkewnessRepairSettings {
    int maxPasses = 30;       ///< passes over the faces near the worst
    double band = 0.9;        ///< faces above band × the worst skewness are worked on
    double maxSeconds = 30;   ///< time limit (0: none); the best state so far is kept
};

struct SkewnessRepairReport {
    double before = 0, after = 0;  ///< worst face skewness
    int passes = 0;
    std::int64_t moves = 0;        ///< accepted node moves
    double worstDeltaRpi = 0, worstWarpage = 0;  ///< the limits kept (the values at the start; warpage in radians)
    double worstNonOrthogonality = 0;            ///< radians, the limit kept for the internal faces
};

/// Lowers the worst face skewness by moving the movable nodes; `points` in place.
/// @param original the unmorphed mesh's quality (for ΔRPI)
/// @param current the quality at `points` as given (the optimiser hands it out)
/// @param movable nodes that may move; `slide` their planes' normals (empty: free)
/// @param progress asked between passes (a cancel throws CancelledError)
SkewnessRepairReport repairSkewness(const VolumeMesh& mesh, const CellShapes& shapes, const CellFaces& faces, const MeshQuality& original,
                                    const MeshQuality& current, const std::vector<char>& movable, const std::vector<std::vector<Vec3>>& slide, std::vector<Vec3>& points,
                                    const SkewnessRepairSettings& settings = {}, const Progress* progress = nullptr);

}  // namespace flowsculpt::morph
