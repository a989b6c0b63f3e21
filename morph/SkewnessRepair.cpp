#include "morph/SkewnessRepair.h"

#include "engine/Error.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace flowsculpt::morph {

namespace {

/// Centroid of cell c from its faces, as cellGeometry computes it (face-centre average, then
/// pyramids from it).
Vec3 cellCentroid(const VolumeMesh& mesh, const CellFaces& faces, std::int32_t c) {
    const std::int64_t first = faces.offsets[std::size_t(c)], last = faces.offsets[std::size_t(c) + 1];
    const std::int64_t n = last - first;
    thread_local std::vector<Vec3> area, centre;  // any number of faces (polyhedra), no allocation per call
    area.resize(std::size_t(n));
    centre.resize(std::size_t(n));
    Vec3 estimate;
    for (std::int64_t k = 0; k < n; ++k) {
        faceGeometry(mesh, faces.faces[std::size_t(first + k)], area[std::size_t(k)], centre[std::size_t(k)]);
        estimate += centre[std::size_t(k)];
    }
    if (n == 0) return estimate;
    estimate = estimate / double(n);
    double volume = 0;
    Vec3 weighted;
    for (std::int64_t k = 0; k < n; ++k) {
        const double sign = faces.owned[std::size_t(first + k)] ? 1.0 : -1.0;
        const double v = sign * dot(area[std::size_t(k)], centre[std::size_t(k)] - estimate) / 3.0;
        volume += v;
        weighted += v * (0.75 * centre[std::size_t(k)] + 0.25 * estimate);
    }
    return volume != 0 ? weighted / volume : estimate;
}

}  // namespace

SkewnessRepairReport repairSkewness(const VolumeMesh& mesh, const CellShapes& shapes, const CellFaces& faces, const MeshQuality& original,
                                    const MeshQuality& current, const std::vector<char>& movable, const std::vector<std::vector<Vec3>>& slide, std::vector<Vec3>& points,
                                    const SkewnessRepairSettings& settings, const Progress* progress) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    const std::int64_t nf = mesh.faceCount(), ni = mesh.internalFaceCount();
    VolumeMesh work = mesh;  // its points follow `points`, so the geometry helpers see the moves
    work.points = points;
    std::vector<char> cyclic(std::size_t(nf), 0);
    for (const BoundaryPatch& p : mesh.patches)
        if (p.type == "cyclic")
            for (std::int64_t f = p.start; f < p.start + p.size; ++f) cyclic[std::size_t(f)] = 1;

    // The limits the moves keep: the current worst ΔRPI and warpage (an inverted mesh is left alone).
    if (current.rpi.size() != std::size_t(shapes.cellCount()) || original.rpi.size() != current.rpi.size())
        throw Error("skewness repair: the quality does not match the mesh");
    const MeshQuality& now = current;
    SkewnessRepairReport report;
    for (std::size_t c = 0; c < now.rpi.size(); ++c) {
        report.worstDeltaRpi = std::max(report.worstDeltaRpi, deltaRpi(original.rpi[c], now.rpi[c]));
        report.worstWarpage = std::max(report.worstWarpage, now.warpage[c]);
    }
    std::vector<double> volume;
    std::vector<Vec3> centre, area, faceCentre;
    // Non-orthogonality of an internal face: the angle between the cell-centre line and the
    // face normal, as checkMesh measures it (cosine here; larger is better).
    auto orthogonality = [](const Vec3& a, const Vec3& d) { return dot(a, d) / (length(a) * length(d) + 1e-300); };
    double worstOrthogonality = 1;  // the limit kept: the smallest cosine at the start
    auto skewAll = [&](std::vector<double>& skew) {
        cellGeometry(work, volume, centre, area, faceCentre);
        skew.assign(std::size_t(nf), 0.0);
        double worst = 0;
        for (std::int64_t f = 0; f < nf; ++f) {
            if (cyclic[std::size_t(f)]) continue;
            if (f < ni)
                worstOrthogonality = std::min(worstOrthogonality, orthogonality(area[std::size_t(f)], centre[std::size_t(mesh.neighbour[std::size_t(f)])] -
                                                                                                       centre[std::size_t(mesh.owner[std::size_t(f)])]));
            const Vec3* other = f < ni ? &centre[std::size_t(mesh.neighbour[std::size_t(f)])] : nullptr;
            skew[std::size_t(f)] = faceSkewness(work, work.points, f, area[std::size_t(f)], faceCentre[std::size_t(f)],
                                                centre[std::size_t(mesh.owner[std::size_t(f)])], other);
            worst = std::max(worst, skew[std::size_t(f)]);
        }
        return worst;
    };
    std::vector<double> skew;
    report.before = report.after = skewAll(skew);
    const double orthogonalityLimit = worstOrthogonality;
    report.worstNonOrthogonality = std::acos(std::clamp(orthogonalityLimit, -1.0, 1.0));
    if (now.negativeCells > 0 || report.before == 0) return report;

    // The worst skewness among the faces of node n's cells, with n where work.points has it;
    // `centres` receives the centroids of those cells, `localOrthogonality` the smallest cosine
    // of their internal faces.
    double localOrthogonality = 1;
    std::vector<std::int64_t> localFaces;
    std::vector<std::pair<std::int32_t, Vec3>> centres;
    auto localWorst = [&](std::size_t n) {
        centres.clear();
        localFaces.clear();
        for (std::int64_t k = shapes.cellOffsets[n]; k < shapes.cellOffsets[n + 1]; ++k) {
            const std::int32_t c = shapes.cellsOfNode[std::size_t(k)];
            centres.emplace_back(c, cellCentroid(work, faces, c));
            for (std::int64_t j = faces.offsets[std::size_t(c)]; j < faces.offsets[std::size_t(c) + 1]; ++j) localFaces.push_back(faces.faces[std::size_t(j)]);
        }
        std::sort(localFaces.begin(), localFaces.end());
        localFaces.erase(std::unique(localFaces.begin(), localFaces.end()), localFaces.end());
        auto centreOf = [&](std::int32_t c) {
            for (const auto& [cell, x] : centres)
                if (cell == c) return x;
            return centre[std::size_t(c)];
        };
        double worst = 0;
        localOrthogonality = 1;
        for (std::int64_t f : localFaces) {
            if (cyclic[std::size_t(f)]) continue;
            Vec3 a, fc;
            faceGeometry(work, f, a, fc);
            const Vec3 owner = centreOf(mesh.owner[std::size_t(f)]);
            Vec3 neighbour;
            if (f < ni) {
                neighbour = centreOf(mesh.neighbour[std::size_t(f)]);
                localOrthogonality = std::min(localOrthogonality, orthogonality(a, neighbour - owner));
            }
            worst = std::max(worst, faceSkewness(work, work.points, f, a, fc, owner, f < ni ? &neighbour : nullptr));
        }
        return worst;
    };
    auto acceptable = [&](std::size_t n, const Vec3& to) {
        for (std::int64_t k = shapes.cellOffsets[n]; k < shapes.cellOffsets[n + 1]; ++k) {
            const std::int32_t c = shapes.cellsOfNode[std::size_t(k)];
            const CellMetrics m = evaluateCell(mesh, shapes, faces, points, c, std::int32_t(n), to);
            if (!(m.minTetVolume > 0) || deltaRpi(original.rpi[std::size_t(c)], m.rpi) > report.worstDeltaRpi || m.warpage > report.worstWarpage)
                return false;
        }
        return true;
    };

    double previous = report.before;
    int stalled = 0;
    std::vector<std::int32_t> candidates, neighbours;
    for (int pass = 0; pass < settings.maxPasses; ++pass) {
        progress::checkCancelled(progress);
        if (settings.maxSeconds > 0 && std::chrono::duration<double>(Clock::now() - start).count() > settings.maxSeconds) break;
        ++report.passes;
        // The movable nodes of the cells on both sides of the faces near the worst.
        candidates.clear();
        const double threshold = settings.band * previous;
        for (std::int64_t f = 0; f < nf; ++f) {
            if (skew[std::size_t(f)] < threshold) continue;
            for (std::int32_t c : {mesh.owner[std::size_t(f)], f < ni ? mesh.neighbour[std::size_t(f)] : -1}) {
                if (c < 0) continue;
                const std::int32_t* q = shapes.cellNodes(c);
                for (int k = 0; k < shapes.nodeCount(c); ++k)
                    if (movable[std::size_t(q[k])]) candidates.push_back(q[k]);
            }
        }
        std::sort(candidates.begin(), candidates.end());
        candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
        for (std::int32_t node : candidates) {
            const std::size_t n = std::size_t(node);
            const Vec3 x = points[n];
            const double current = localWorst(n);
            // Trial places: towards the average of the edge neighbours, and along each edge.
            neighbours.clear();
            for (std::int64_t k = shapes.cellOffsets[n]; k < shapes.cellOffsets[n + 1]; ++k) {
                const std::int32_t c = shapes.cellsOfNode[std::size_t(k)];
                const std::int32_t* q = shapes.cellNodes(c);
                for (const auto& e : shapeEdges(shapes.kind[std::size_t(c)])) {
                    if (q[e[0]] == node) neighbours.push_back(q[e[1]]);
                    if (q[e[1]] == node) neighbours.push_back(q[e[0]]);
                }
            }
            std::sort(neighbours.begin(), neighbours.end());
            neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
            if (neighbours.empty()) continue;
            Vec3 average;
            for (std::int32_t m : neighbours) average += points[std::size_t(m)];
            average = average / double(neighbours.size());
            std::vector<Vec3> trials;
            for (double t : {0.15, 0.35, 0.7}) trials.push_back(x + t * (average - x));
            for (std::int32_t m : neighbours)
                for (double s : {0.05, 0.15, -0.05, -0.15}) trials.push_back(x + s * (points[std::size_t(m)] - x));
            double best = current;
            Vec3 bestPlace = x;
            std::vector<std::pair<std::int32_t, Vec3>> bestCentres;
            for (Vec3 to : trials) {
                Vec3 v = to - x;
                for (const Vec3& normal : slide[n]) v -= dot(v, normal) * normal;
                to = x + v;
                if (length(v) == 0) continue;
                work.points[n] = to;
                const double w = localWorst(n);
                if (w < best - 1e-9 && localOrthogonality >= orthogonalityLimit && acceptable(n, to)) {
                    best = w;
                    bestPlace = to;
                    bestCentres = centres;
                }
            }
            work.points[n] = bestPlace;
            if (bestPlace == x) continue;
            points[n] = bestPlace;
            for (const auto& [c, cx] : bestCentres) centre[std::size_t(c)] = cx;
            ++report.moves;
        }
        const double worst = skewAll(skew);
        report.after = worst;
        if (worst > previous - 1e-6) {
            if (++stalled >= 3) break;
        } else {
            stalled = 0;
        }
        previous = worst;
    }
    return report;
}

}  // namespace flowsculpt::morph
