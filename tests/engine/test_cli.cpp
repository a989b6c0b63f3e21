// The `flowsculpt sculpt` command end to end, and its output checked by outside tools.
#include "support/TestSupport.h"

#include "engine/io/MeshIO.h"

#include <nlohmann/json.hpp>

#include <algorithm>

#include <filesystem>

using namespace flowsculpt;
namespace fs = std::filesystem;

namespace {
const std::string kExe = FLOWSCULPT_EXE;
const std::string kAssets = std::string(FLOWSCULPT_SOURCE_DIR) + "/assets/blade/";
}  // namespace

TEST_CASE("sculpt: the demo blade with the 15 pin fins", "[cli]") {
    test::TempDir dir;
    const std::string out = dir.file("out");
    std::string log;
    const int status = test::run(kExe + " -q sculpt --geometry " + kAssets + "blade.stl --tools " +
                                     kAssets + "pinfins.cfg --voxel 0.001 --out " + out,
                                 &log);
    INFO(log);
    REQUIRE(status == 0);
    const auto report = nlohmann::json::parse(test::readText(out + "/report.json"));
    for (const char* key :
         {"volume", "area", "bbox", "active_voxels", "triangles", "repairs", "seconds"})
        CHECK(report.contains(key));
    CHECK(report["edits"] == 15);
    CHECK(report["volume"].get<double>() > 0);
    CHECK(report["seconds"].contains("level_set"));

    // The pins add material: compare with the blade alone.
    const std::string bare = dir.file("bare");
    REQUIRE(test::run(kExe + " -q sculpt --geometry " + kAssets + "blade.stl --voxel 0.001 --out " +
                      bare) == 0);
    const auto bareReport = nlohmann::json::parse(test::readText(bare + "/report.json"));
    CHECK(report["volume"].get<double>() > bareReport["volume"].get<double>());

    if (test::haveTool("admesh")) {
        std::string stats;
        REQUIRE(test::run("admesh " + out + "/surface.stl", &stats) == 0);
        INFO(stats);
        CHECK(stats.find("Number of parts       :     1") != std::string::npos);
        CHECK(stats.find("Total disconnected facets        :     0") != std::string::npos);
    }
    if (test::haveTool("vdb_print")) {
        std::string stats;
        CHECK(test::run("vdb_print -l " + out + "/geometry.vdb", &stats) == 0);
        CHECK(stats.find("geometry") != std::string::npos);
    }
}

TEST_CASE("sculpt: bad input gives a message, a non-zero status and no output", "[cli][errors]") {
    test::TempDir dir;
    test::writeText(dir.file("bad.cfg"), "1\n2\n-1\n0\n0\n0\n0.1\nlong\n0\n0\n0\n");
    std::string log;
    const std::string out = dir.file("out");
    const int status = test::run(kExe + " -q sculpt --geometry " + kAssets + "blade.stl --tools " +
                                     dir.file("bad.cfg") + " --out " + out,
                                 &log);
    CHECK(status != 0);
    CHECK(log.find("bad.cfg:line 8") != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(out + "/report.json"));
    CHECK(test::run(kExe + " -q sculpt --geometry " + dir.file("missing.stl") + " --out " + out,
                    &log) != 0);
    CHECK(log.find("missing.stl") != std::string::npos);
    CHECK(test::run(kExe + " sculpt --out " + out, &log) != 0);  // --geometry is required
}

namespace {
std::string caseText(const std::string& extra, const std::string& domain) {
    return "[geometry]\nsurface = \"" + kAssets + "blade.stl\"\nvoxel = 0.002\n" + extra +
           "\n[domain]\n" + domain;
}
const std::string kDomain = "min = [-0.02, -0.06, 0.0]\nmax = [0.1, 0.03, 0.15]\ncells = [6, 5, "
                            "8]\nlevels = 1\nbuffer = 1\n";
}  // namespace

TEST_CASE("mesh: the demo blade, all three formats, checked by OpenFOAM", "[cli][mesh]") {
    test::TempDir dir;
    test::writeText(dir.file("case.toml"),
                    caseText("", kDomain + "seed = [-0.015, 0.0, 0.07]\n[domain.patches]\nxmin = "
                                           "\"inlet\"\nxmax = \"outlet\"\n"));
    std::string log;
    const std::string out = dir.file("out");
    REQUIRE(test::run(kExe + " -q mesh " + dir.file("case.toml") + " --out " + out, &log) == 0);
    const auto report = nlohmann::json::parse(test::readText(out + "/report.json"));
    for (const char* key :
         {"cells", "cells_per_level", "faces", "points", "voids", "memory_bytes", "seconds"})
        CHECK(report.contains(key));
    for (const char* key : {"total", "fluid", "solid", "cut"}) CHECK(report["cells"].contains(key));
    CHECK(report["cells"]["total"].get<std::int64_t>() ==
          report["cells"]["fluid"].get<std::int64_t>() +
              report["cells"]["solid"].get<std::int64_t>());
    // Each file holds the mesh the report describes: all cells in the VTU (with its cell data),
    // the fluid region in Fluent's and OpenFOAM's.
    const std::int64_t total = report["cells"]["total"], fluid = report["cells"]["fluid"];
    std::vector<CellField> fields;
    const VolumeMesh vtu = readVtu(out + "/mesh.vtu", &fields);
    CHECK(vtu.cellCount == total);
    CHECK(vtu.faceCount() == report["faces"].get<std::int64_t>());
    CHECK(std::any_of(fields.begin(), fields.end(),
                      [](const CellField& f) { return f.name == "zone"; }));
    CHECK(readFluent(out + "/mesh.msh").cellCount == fluid);
    const VolumeMesh foam = readOpenFoam(out + "/openfoam/constant/polyMesh");
    CHECK(foam.cellCount == fluid);
    CHECK(foam.faceCount() == report["exported"]["faces"].get<std::int64_t>());
    CHECK(foam.pointCount() == report["exported"]["points"].get<std::int64_t>());
    if (test::haveTool("checkMesh")) {
        REQUIRE(test::run("export WM_PROJECT_DIR=/usr/share/openfoam; cd " + out +
                              "/openfoam && checkMesh",
                          &log) == 0);
        INFO(log);
        CHECK(log.find("Mesh OK.") != std::string::npos);
    }
    // convert: Fluent -> VTU -> OpenFOAM.
    REQUIRE(test::run(kExe + " convert " + out + "/mesh.msh " + dir.file("c.vtu"), &log) == 0);
    REQUIRE(test::run(kExe + " convert " + dir.file("c.vtu") + " " + dir.file("foamcase"), &log) ==
            0);
    CHECK(fs::exists(dir.file("foamcase/constant/polyMesh/owner")));
    CHECK(test::run(kExe + " convert " + dir.file("missing.vtu") + " " + dir.file("x.msh"), &log) !=
          0);
    CHECK(log.find("missing.vtu") != std::string::npos);
}

TEST_CASE("case file: bad keys, types and values name the key and the line", "[cli][case]") {
    test::TempDir dir;
    struct Bad {
        std::string text, fragment;
    };
    const std::vector<Bad> cases = {
        {caseText("colour = \"red\"", kDomain), "line 4"},
        {caseText("", kDomain + "levles = 2\n"), "unknown key 'domain.levles'"},
        {caseText("", "min = [0, 0, 0]\nmax = [1, 1, 0]\ncells = [2, 2, 2]\n"),
         "'domain.max' must be greater"},
        {caseText("", "min = [0, 0, 0]\nmax = [1, 1, 1]\ncells = [2, 0, 2]\n"),
         "'domain.cells' must be at least 1"},
        {caseText("", "min = [0, 0, 0]\nmax = [1, 1, 1]\ncells = [2, \"two\", 2]\n"),
         "'domain.cells' must be an array of three integers"},
        {caseText("", "min = [0, 0, 0]\nmax = [1, 1, 1]\ncells = [2, 2, 2]\nbuffer = 1.5\n"),
         "'domain.buffer' must be an integer"},
        {caseText("", kDomain + "seed = [0.0106, 0.0070, 0.07]\n"), "line 11: domain.seed"},
        {caseText("", kDomain + "[[domain.periodic]]\npair = [\"ymin\", \"zmax\"]\n"),
         "opposite faces"},
        {"[geometry]\nsurface = \"nope.stl\"\n", "nope.stl"},
        {caseText("", kDomain + "[[domain.patch]]\nname = \"plate\"\nface = \"ymin\"\n"
                                "min = [0.2, 0, 0]\nmax = [0.3, 0, 0.1]\n"),
         "'domain.patch[1].min' the rectangle lies outside face ymin"},
        {caseText("", kDomain + "[[domain.patch]]\nname = \"plate\"\nface = \"top\"\n"
                                "min = [0, 0, 0]\nmax = [0.1, 0, 0.1]\n"),
         "'domain.patch[1].face' is 'top'"},
        {caseText("", kDomain + "[[domain.patch]]\nname = \"a b\"\nface = \"ymin\"\n"
                                "min = [0, 0, 0]\nmax = [0.1, 0, 0.1]\n"),
         "'domain.patch[1].name' must be a non-empty name"},
    };
    for (std::size_t i = 0; i < cases.size(); ++i) {
        const std::string file = dir.file("bad" + std::to_string(i) + ".toml");
        test::writeText(file, cases[i].text);
        std::string log;
        const int status = test::run(
            kExe + " -q mesh " + file + " --out " + dir.file("o" + std::to_string(i)), &log);
        INFO(cases[i].text << "\n--> " << log);
        CHECK(status != 0);
        CHECK(log.find(cases[i].fragment) != std::string::npos);
        CHECK(log.find("bad" + std::to_string(i) + ".toml") != std::string::npos);
        CHECK_FALSE(fs::exists(dir.file("o" + std::to_string(i) + "/report.json")));
    }
}

TEST_CASE("mesh: --format picks the files, --region all keeps both zones, --snap moves the wall "
          "onto the surface",
          "[cli][mesh][snap]") {
    test::TempDir dir;
    test::writeText(dir.file("case.toml"),
                    caseText("", kDomain + "seed = [-0.015, 0.0, 0.07]\n[domain.patches]\nxmin = "
                                           "\"inlet\"\nxmax = \"outlet\"\n"));
    std::string log;
    auto mesh = [&](const std::string& out, const std::string& options) {
        const int status = test::run(
            kExe + " -q mesh " + dir.file("case.toml") + " --out " + out + " " + options, &log);
        INFO(log);
        REQUIRE(status == 0);
        return nlohmann::json::parse(test::readText(out + "/report.json"));
    };
    // Only the format asked for.
    const std::string vtuOnly = dir.file("vtu");
    const auto r1 = mesh(vtuOnly, "--format vtu");
    CHECK(readVtu(vtuOnly + "/mesh.vtu").cellCount == r1["cells"]["total"].get<std::int64_t>());
    CHECK_FALSE(fs::exists(vtuOnly + "/mesh.msh"));
    CHECK_FALSE(fs::exists(vtuOnly + "/openfoam"));
    CHECK(test::run(kExe + " -q mesh " + dir.file("case.toml") + " --out " + dir.file("bad") +
                        " --format stl",
                    &log) != 0);
    CHECK(log.find("stl") != std::string::npos);
    CHECK_FALSE(fs::exists(dir.file("bad/report.json")));
    // Both zones: Fluent gets every cell, fluid and solid, in two zones.
    const std::string all = dir.file("all");
    const auto r2 = mesh(all, "--format fluent --region all");
    const VolumeMesh both = readFluent(all + "/mesh.msh");
    CHECK(both.cellCount == r2["cells"]["total"].get<std::int64_t>());
    std::int64_t zoned = 0;
    for (const CellZone& z : both.cellZones) zoned += std::int64_t(z.cells.size());
    CHECK(both.cellZones.size() == 2);
    CHECK(zoned == both.cellCount);
    // Snapped: the wall nodes move onto the surface (the report's distances) and no cell is
    // left inverted; against the castellated export, the wall's points have moved.
    const std::string plain = dir.file("plain"), snapped = dir.file("snapped");
    mesh(plain, "--format openfoam");
    const auto r3 = mesh(snapped, "--format openfoam --snap");
    REQUIRE(r3.contains("snap"));
    const auto& snap = r3["snap"];
    INFO(snap.dump());
    CHECK(snap["distance_after"]["mean"].get<double>() <
          0.1 * snap["distance_before"]["mean"].get<double>());
    CHECK(snap["negative_cells_after_repair"].get<int>() == 0);
    const VolumeMesh a = readOpenFoam(plain + "/openfoam/constant/polyMesh"),
                     b = readOpenFoam(snapped + "/openfoam/constant/polyMesh");
    REQUIRE(a.pointCount() == b.pointCount());
    CHECK(a.owner == b.owner);  // the same topology
    std::int64_t moved = 0;
    for (std::size_t i = 0; i < a.points.size(); ++i) moved += !(a.points[i] == b.points[i]);
    CHECK(moved >=
          snap["wall_nodes"].get<std::int64_t>() - snap["scaled_back_nodes"].get<std::int64_t>());
    if (test::haveTool("checkMesh")) {
        REQUIRE(test::run("export WM_PROJECT_DIR=/usr/share/openfoam; cd " + snapped +
                              "/openfoam && checkMesh",
                          &log) == 0);
        INFO(log);
        CHECK(log.find("Mesh OK.") != std::string::npos);
    }
}
