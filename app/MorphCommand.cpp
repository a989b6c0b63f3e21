#include "app/MorphCommand.h"

#include "app/Report.h"
#include "engine/Error.h"
#include "engine/MeshIO.h"
#include "morph/CellShapes.h"
#include "morph/Ffd.h"
#include "morph/Layers.h"
#include "morph/Morph.h"
#include "morph/Quality.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

namespace fs = std::filesystem;

namespace flowsculpt::app {

namespace {

using namespace flowsculpt::morph;

double finiteOr(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

nlohmann::json qualitySummary(const VolumeMesh& mesh, const CellShapes& shapes, const MeshQuality& q, const std::vector<double>* delta) {
    nlohmann::json j;
    const auto counts = shapes.counts();
    j["cells"] = {{"total", mesh.cellCount}, {"hex", counts[std::size_t(CellKind::Hex)]}, {"prism", counts[std::size_t(CellKind::Prism)]},
                  {"tet", counts[std::size_t(CellKind::Tet)]}, {"pyramid", counts[std::size_t(CellKind::Pyramid)]},
                  {"polyhedron", counts[std::size_t(CellKind::Polyhedron)]}};
    j["points"] = mesh.points.size();
    j["negative_cells"] = q.negativeCells;
    j["min_tet_volume"] = q.minTetVolume.empty() ? 0.0 : *std::min_element(q.minTetVolume.begin(), q.minTetVolume.end());
    j["min_rpi"] = q.rpi.empty() ? 0.0 : *std::min_element(q.rpi.begin(), q.rpi.end());
    j["worst_warpage_deg"] = q.worstWarpage * 180.0 / M_PI;
    // The ten worst cells (negative first, then by ΔRPI), where to look in the mesh.
    {
        std::vector<std::int32_t> order(std::size_t(mesh.cellCount));
        for (std::size_t c = 0; c < order.size(); ++c) order[c] = std::int32_t(c);
        auto badness = [&](std::int32_t c) {
            const double v = q.minTetVolume[std::size_t(c)];
            return std::pair<int, double>(v <= 0 ? 1 : 0, delta ? finiteOr((*delta)[std::size_t(c)], 1e300) : -q.rpi[std::size_t(c)]);
        };
        const std::size_t k = std::min<std::size_t>(10, order.size());
        std::partial_sort(order.begin(), order.begin() + std::ptrdiff_t(k), order.end(), [&](std::int32_t a, std::int32_t b) { return badness(a) > badness(b); });
        nlohmann::json worst = nlohmann::json::array();
        for (std::size_t i = 0; i < k; ++i) {
            const std::int32_t c = order[i];
            Vec3 centre;
            for (int n = 0; n < shapes.nodeCount(c); ++n) centre += mesh.points[std::size_t(shapes.cellNodes(c)[n])];
            centre = centre / double(shapes.nodeCount(c));
            nlohmann::json w = {{"cell", c}, {"kind", toString(shapes.kind[std::size_t(c)])}, {"centre", {centre.x, centre.y, centre.z}},
                                {"min_tet_volume", q.minTetVolume[std::size_t(c)]}, {"rpi", q.rpi[std::size_t(c)]}};
            if (delta) w["delta_rpi"] = finiteOr((*delta)[std::size_t(c)], 1e300);
            worst.push_back(w);
        }
        j["worst_cells"] = worst;
    }
    if (delta) {
        double worst = 0;
        std::int64_t above = 0;
        for (double d : *delta) worst = std::max(worst, d), above += d > 2.0;
        j["worst_delta_rpi"] = finiteOr(worst, 1e300);
        j["cells_delta_rpi_above_2"] = above;
    }
    return j;
}

/// quality.vtu: ΔRPI, warpage (degrees) and the smallest tetrahedron volume per cell and per
/// node (node = worst of its cells), on the given points.
void writeQualityVtu(const std::string& path, const VolumeMesh& mesh, const CellShapes& shapes, const MeshQuality& q, const std::vector<double>& delta) {
    std::vector<double> deltaCapped(delta.size()), warpDeg(q.warpage.size());
    for (std::size_t i = 0; i < delta.size(); ++i) deltaCapped[i] = std::min(finiteOr(delta[i], 1e30), 1e30);
    for (std::size_t i = 0; i < warpDeg.size(); ++i) warpDeg[i] = q.warpage[i] * 180.0 / M_PI;
    std::vector<CellField> cells = {{"delta_rpi", 1, deltaCapped}, {"warpage_deg", 1, warpDeg}, {"min_tet_volume", 1, q.minTetVolume}};
    std::vector<double> kind(std::size_t(mesh.cellCount));
    for (std::size_t c = 0; c < kind.size(); ++c) kind[c] = double(int(shapes.kind[c]));
    cells.push_back({"cell_kind", 1, kind});
    std::vector<CellField> nodes = {{"delta_rpi", 1, nodeWorst(shapes, deltaCapped, true)},
                                    {"warpage_deg", 1, nodeWorst(shapes, warpDeg, true)},
                                    {"min_tet_volume", 1, nodeWorst(shapes, q.minTetVolume, false)}};
    writeVtu(path, mesh, cells, nodes);
}

std::vector<std::string> outputFormats(const MorphOptions& o) {
    if (!o.formats.empty()) return o.formats;
    switch (meshFormatOf(o.mesh)) {
    case MeshFormat::Fluent: return {"fluent"};
    case MeshFormat::OpenFoam: return {"openfoam"};
    case MeshFormat::Vtu: return {"vtu"};
    }
    return {"vtu"};
}

void writeMorphed(const fs::path& dir, const VolumeMesh& mesh, const std::vector<std::string>& formats) {
    fs::create_directories(dir);
    for (const std::string& f : formats) {
        if (f == "fluent") writeFluent((dir / "mesh.msh").string(), mesh);
        else if (f == "vtu") writeVtu((dir / "mesh.vtu").string(), mesh);
        else if (f == "openfoam") {
            writeOpenFoam((dir / "openfoam" / "constant" / "polyMesh").string(), mesh);
            writeOpenFoamSystemFiles((dir / "openfoam").string());
        } else throw ConfigError("--format: unknown mesh format '" + f + "' (vtu, openfoam, fluent)");
    }
}

}  // namespace

void runMorphFlag(const MorphOptions& o) {
    if (o.walls.empty()) throw ConfigError("morph flag: --walls names the wall patches (comma-separated)");
    StageTimer timer;
    timer.start("read");
    const VolumeMesh mesh = readMesh(o.mesh);
    timer.start("cells");
    const CellShapes shapes = classifyCells(mesh);
    timer.start("flag");
    const LayerFlags flags = flagLayers(mesh, shapes, o.walls, o.levels < 0 ? 5 : o.levels);
    timer.start("write");
    const std::string path = layerFileFor(o.mesh);
    writeLayerFile(path, flags);
    timer.stop();
    if (!o.quiet) {
        std::printf("flagged layers on %zu wall patch(es), %d levels; nodes per level:", o.walls.size(), flags.levels);
        for (std::int64_t n : flags.countPerLevel()) std::printf(" %lld", static_cast<long long>(n));
        std::printf("\nwrote %s\n", path.c_str());
    }
    if (!o.outDir.empty()) {
        fs::create_directories(o.outDir);
        nlohmann::json r;
        r["mesh"] = o.mesh;
        r["pointer_file"] = path;
        r["walls"] = o.walls;
        r["levels"] = flags.levels;
        r["nodes_per_level"] = flags.countPerLevel();
        r["seconds"] = timer.seconds();
        writeJson((fs::path(o.outDir) / "report.json").string(), r);
    }
}

void runMorphApply(const MorphOptions& o) {
    if (o.ffd.empty()) throw ConfigError("morph apply: --ffd names the FFD file");
    if (o.outDir.empty()) throw ConfigError("morph apply: --out names the output folder");
    if (o.stack < 1 || o.stack > 1000) throw ConfigError("--stack must be 1 to 1000");
    StageTimer timer;
    timer.start("read");
    const FfdBox box = readFfdFile(o.ffd);
    const VolumeMesh mesh = readMesh(o.mesh);
    timer.start("cells");
    const CellShapes shapes = classifyCells(mesh);
    const CellFaces faces = cellFaces(mesh);
    const MeshQuality original = meshQuality(mesh, shapes, faces, mesh.points);
    // The layers: the pointer file from the first run, or flagged now when there is none.
    timer.start("layers");
    std::vector<std::string> walls = !o.walls.empty() ? o.walls : box.walls;
    const std::string pointerFile = layerFileFor(o.mesh);
    LayerFlags layers;
    std::string layerSource = "none";
    if (fs::exists(pointerFile)) {
        layers = readLayerFile(pointerFile, mesh);
        if (walls.empty()) walls = layers.walls;
        layerSource = pointerFile;
    } else if (!walls.empty()) {
        layers = flagLayers(mesh, shapes, walls, o.levels >= 0 ? o.levels : (box.levels > 0 ? box.levels : 5));
        layerSource = "flagged now (no pointer file)";
    }
    if (walls.empty()) throw ConfigError(o.ffd + ": no wall patches: give --walls or 'walls' in the FFD file");
    timer.stop();

    nlohmann::json report;
    report["mesh"] = o.mesh;
    report["ffd"] = o.ffd;
    report["walls"] = walls;
    report["layers"] = {{"source", layerSource}, {"levels", layers.levels}, {"nodes_per_level", layers.countPerLevel()}};
    report["before"] = qualitySummary(mesh, shapes, original, nullptr);
    nlohmann::json stack = nlohmann::json::array();
    const std::vector<std::string> formats = outputFormats(o);
    for (int k = 1; k <= o.stack; ++k) {
        MorphSettings settings;
        settings.walls = walls;
        settings.moving = o.moving;
        settings.scale = double(k) / double(o.stack);
        settings.stiffnessExponent = o.stiffnessExponent;
        settings.optimise = o.optimise;
        settings.optimiser.seed = o.seed;
        settings.optimiser.maxSeconds = o.optimiseSeconds;
        MorphReport mr;
        VolumeMesh morphed = mesh;
        morphed.points = morphPoints(mesh, shapes, faces, layers.root.empty() ? nullptr : &layers, box, settings, mr);
        const auto t0 = std::chrono::steady_clock::now();
        const MeshQuality q = meshQuality(morphed, shapes, faces, morphed.points);
        const std::vector<double> delta = deltaRpi(original.rpi, q.rpi);
        const fs::path dir = o.stack == 1 ? fs::path(o.outDir) : fs::path(o.outDir) / ("morph_" + std::to_string(k));
        writeMorphed(dir, morphed, formats);
        writeQualityVtu((dir / "quality.vtu").string(), morphed, shapes, q, delta);
        mr.seconds["write"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

        nlohmann::json m;
        m["scale"] = settings.scale;
        m["folder"] = dir.string();
        m["nodes_in_box"] = mr.nodesInBox;
        m["wall_nodes_moved"] = mr.wallNodesMoved;
        m["layer_nodes_moved"] = mr.layerNodesMoved;
        m["sliding_nodes"] = mr.slidingNodes;
        m["newton_failures"] = mr.newtonFailures;
        m["springs"] = {{"unknowns", mr.springs.unknowns}, {"edges", mr.springs.edges}, {"iterations", mr.springs.iterations}, {"relative_residual", mr.springs.error}};
        const OptimiserReport& op = mr.optimiser;
        nlohmann::json steps = nlohmann::json::array();
        for (const OptimiserStep& s : op.steps)
            steps.push_back({{"phase", s.phase}, {"step", s.step}, {"flagged_nodes", s.flaggedNodes}, {"negative_cells", s.negativeCells},
                             {"worst_delta_rpi", finiteOr(s.worstDeltaRpi, 1e300)}, {"worst_warpage_deg", s.worstWarpage * 180.0 / M_PI}});
        m["optimiser"] = {{"negative_before", op.negativeBefore}, {"negative_after", op.negativeAfter},
                          {"worst_delta_rpi_before", finiteOr(op.worstDeltaRpiBefore, 1e300)}, {"worst_delta_rpi_after", finiteOr(op.worstDeltaRpiAfter, 1e300)},
                          {"flagged_before", op.flaggedBefore}, {"flagged_after", op.flaggedAfter}, {"restarts", op.restarts}, {"timed_out", op.timedOut}, {"steps", steps}};
        m["after"] = qualitySummary(morphed, shapes, q, &delta);
        m["seconds"] = mr.seconds;
        stack.push_back(m);
        if (!o.quiet)
            std::printf("morph %d/%d: %lld wall nodes moved, %lld layer nodes; negative cells %lld -> %lld, worst dRPI %.3g -> %.3g\n", k, o.stack,
                        static_cast<long long>(mr.wallNodesMoved), static_cast<long long>(mr.layerNodesMoved), static_cast<long long>(op.negativeBefore),
                        static_cast<long long>(q.negativeCells), op.worstDeltaRpiBefore, m["after"]["worst_delta_rpi"].get<double>());
    }
    report["morphs"] = stack;
    report["seconds"] = timer.seconds();
    writeJson((fs::path(o.outDir) / "report.json").string(), report);
}

void runMorphQuality(const MorphOptions& o) {
    const VolumeMesh mesh = readMesh(o.mesh);
    const CellShapes shapes = classifyCells(mesh);
    const CellFaces faces = cellFaces(mesh);
    const MeshQuality q = meshQuality(mesh, shapes, faces, mesh.points);
    nlohmann::json r;
    r["mesh"] = o.mesh;
    if (!o.reference.empty()) {
        const VolumeMesh ref = readMesh(o.reference);
        if (ref.cellCount != mesh.cellCount || ref.points.size() != mesh.points.size() || ref.facePoints != mesh.facePoints)
            throw InputError(o.reference, "", "is not the same mesh topology as " + o.mesh + " (cells, points or faces differ)");
        const MeshQuality rq = meshQuality(ref, shapes, faces, ref.points);
        const std::vector<double> delta = deltaRpi(rq.rpi, q.rpi);
        r["reference"] = o.reference;
        r["quality"] = qualitySummary(mesh, shapes, q, &delta);
        if (!o.outDir.empty()) {
            fs::create_directories(o.outDir);
            writeQualityVtu((fs::path(o.outDir) / "quality.vtu").string(), mesh, shapes, q, delta);
        }
    } else {
        r["quality"] = qualitySummary(mesh, shapes, q, nullptr);
        if (!o.outDir.empty()) {
            fs::create_directories(o.outDir);
            writeQualityVtu((fs::path(o.outDir) / "quality.vtu").string(), mesh, shapes, q, std::vector<double>(q.rpi.size(), 0.0));
        }
    }
    if (!o.outDir.empty()) writeJson((fs::path(o.outDir) / "report.json").string(), r);
    std::printf("%s\n", r.dump(2).c_str());
}

}  // namespace flowsculpt::app
