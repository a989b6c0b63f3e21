// The `flowsculpt sculpt` command end to end, and its output checked by outside tools.
#include "support/TestSupport.h"

#include <nlohmann/json.hpp>

using namespace flowsculpt;

namespace {
const std::string kExe = FLOWSCULPT_EXE;
const std::string kAssets = std::string(FLOWSCULPT_SOURCE_DIR) + "/assets/blade/";
}  // namespace

TEST_CASE("sculpt: the demo blade with the 15 pin fins", "[cli]") {
    test::TempDir dir;
    const std::string out = dir.file("out");
    std::string log;
    const int status = test::run(kExe + " -q sculpt --geometry " + kAssets + "blade.stl --tools " + kAssets +
                                     "pinfins.cfg --voxel 0.001 --out " + out,
                                 &log);
    INFO(log);
    REQUIRE(status == 0);
    const auto report = nlohmann::json::parse(test::readText(out + "/report.json"));
    for (const char* key : {"volume", "area", "bbox", "active_voxels", "triangles", "repairs", "seconds"})
        CHECK(report.contains(key));
    CHECK(report["edits"] == 15);
    CHECK(report["volume"].get<double>() > 0);
    CHECK(report["seconds"].contains("level_set"));

    // The pins add material: compare with the blade alone.
    const std::string bare = dir.file("bare");
    REQUIRE(test::run(kExe + " -q sculpt --geometry " + kAssets + "blade.stl --voxel 0.001 --out " + bare) == 0);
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
    CHECK(test::run(kExe + " -q sculpt --geometry " + dir.file("missing.stl") + " --out " + out, &log) != 0);
    CHECK(log.find("missing.stl") != std::string::npos);
    CHECK(test::run(kExe + " sculpt --out " + out, &log) != 0);  // --geometry is required
}
