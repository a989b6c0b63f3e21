// Tool files (the paper's legacy format and TOML) and the edit document with undo/redo.
#include "support/TestSupport.h"

#include "engine/core/Error.h"
#include "engine/core/TomlSupport.h"
#include "engine/geometry/Document.h"
#include "engine/io/SurfaceIO.h"
#include "engine/io/ToolFile.h"

using namespace flowsculpt;

namespace {

const char* kPaperFig13 = R"(2      --> Number of tools
2       --> Tool 1: type = cylinder
-1      --> Tool 1: operation = add
-0.00169 --> Tool 1: x-coordinate
0.0175  --> Tool 1: y-coordinate
0.091666 --> Tool 1: z-coordinate
0.009666 --> Tool 1: radius
0.011154 --> Tool 1: length
0.0      --> Tool 1: angle 1
0.0      --> Tool 1: angle 2
0.0      --> Tool 1: angle 3
2       --> Tool 2: type = cylinder
-1      --> Tool 2: operation = add
-0.00169 --> Tool 2: x-coordinate
0.0175  --> Tool 2: y-coordinate
0.136666 --> Tool 2: z-coordinate
0.0060  --> Tool 2: radius
0.011154 --> Tool 2: length
0.0      --> Tool 2: angle 1
0.0      --> Tool 2: angle 2
0.0      --> Tool 2: angle 3
)";

}  // namespace

TEST_CASE("the paper's Fig. 13 tool file is read as written", "[toolfile]") {
    const auto tools = parseLegacyToolFile(kPaperFig13, "fig13.cfg");
    REQUIRE(tools.size() == 2);
    CHECK(tools[0].shape == ToolShape::Cylinder);
    CHECK(tools[0].operation == ToolOperation::Add);
    CHECK(tools[0].center == Vec3{-0.00169, 0.0175, 0.091666});
    CHECK(tools[0].radius == 0.009666);
    CHECK(tools[0].length == 0.011154);
    CHECK(tools[1].center.z == 0.136666);
    CHECK(tools[1].radius == 0.006);
}

TEST_CASE("legacy tool file round trip: write, read, same tools", "[toolfile]") {
    std::vector<Tool> tools = parseLegacyToolFile(kPaperFig13, "fig13.cfg");
    Tool box;
    box.shape = ToolShape::Box;
    box.operation = ToolOperation::Remove;
    box.center = {0.1, 1.0 / 3.0, -2e-7};
    box.radius = 0.25;
    box.length = 0.125;
    box.angles = {12.5, -90, 1e-3};
    tools.push_back(box);
    Tool surf;
    surf.shape = ToolShape::Surface;
    surf.file = "fins/profiled fin.stl";
    surf.center = {0, 0.01, 0.02};
    tools.push_back(surf);
    Tool ball;
    ball.shape = ToolShape::Sphere;
    ball.radius = 0.5;
    tools.push_back(ball);
    const std::string text = formatLegacyToolFile(tools);
    const auto back = parseLegacyToolFile(text, "round.cfg");
    REQUIRE(back.size() == tools.size());
    for (std::size_t i = 0; i < tools.size(); ++i) CHECK(back[i] == tools[i]);
    CHECK(formatLegacyToolFile(back) == text);
    // And through TOML.
    const auto viaToml = parseTomlTools(formatTomlTools(tools), "round.toml");
    REQUIRE(viaToml.size() == tools.size());
    for (std::size_t i = 0; i < tools.size(); ++i) CHECK(viaToml[i] == tools[i]);
    // The bundled study input parses.
    const auto pins =
        readToolFile(std::string(FLOWSCULPT_SOURCE_DIR) + "/assets/blade/pinfins.cfg");
    CHECK(pins.size() == 15);
    for (const Tool& t : pins) CHECK(t.shape == ToolShape::Cylinder);
}

TEST_CASE("legacy tool file: broken input names the line", "[toolfile][errors]") {
    const std::string text = kPaperFig13;
    SECTION("truncated") {
        test::requireError(
            [&] { parseLegacyToolFile(text.substr(0, text.find("0.0060")), "t.cfg"); },
            {"t.cfg", "declares 2 tools"});
    }
    SECTION("truncated in the last tool") {
        // A surface tool needs 11 values; the count check (10 per tool) passes, the tool does not.
        test::requireError(
            [&] { parseLegacyToolFile("1\n4\nfin.stl\n-1\n0\n0\n0\n0\n0\n0\n0\n", "t.cfg"); },
            {"t.cfg:line 11", "angle 3", "truncated"});
    }
    SECTION("wrong type") {
        std::string bad = text;
        bad.replace(bad.find("-0.00169"), 8, "left");
        test::requireError([&] { parseLegacyToolFile(bad, "w.cfg"); },
                           {"w.cfg:line 4", "x-coordinate", "'left'"});
    }
    SECTION("NaN") {
        std::string bad = text;
        bad.replace(bad.find("0.009666"), 8, "nan");
        test::requireError([&] { parseLegacyToolFile(bad, "n.cfg"); },
                           {"n.cfg:line 7", "not finite"});
    }
    SECTION("huge count") {
        std::string bad = "1000000000 --> tools\n" + text.substr(text.find('\n') + 1);
        test::requireError([&] { parseLegacyToolFile(bad, "h.cfg"); },
                           {"h.cfg:line 1", "declares 1000000000"});
    }
    SECTION("unknown tool type and operation") {
        std::string bad = text;
        bad.replace(bad.find("2       --> Tool 1"), 1, "7");
        test::requireError([&] { parseLegacyToolFile(bad, "u.cfg"); },
                           {"u.cfg:line 2", "type 7 unknown"});
        std::string badOp = text;
        badOp.replace(badOp.find("-1      --> Tool 1"), 2, "0 ");
        test::requireError([&] { parseLegacyToolFile(badOp, "o.cfg"); },
                           {"o.cfg:line 3", "operation 0"});
    }
    SECTION("negative radius") {
        std::string bad = text;
        bad.replace(bad.find("0.009666"), 8, "-0.1");
        test::requireError([&] { parseLegacyToolFile(bad, "r.cfg"); },
                           {"r.cfg", "radius must be positive"});
    }
    SECTION("garbage") {
        test::requireError([&] { parseLegacyToolFile("\x01\x02garbage\n", "g.cfg"); },
                           {"g.cfg:line 1"});
        test::requireError([&] { parseLegacyToolFile("", "e.cfg"); }, {"e.cfg", "truncated"});
    }
    SECTION("trailing values") {
        test::requireError([&] { parseLegacyToolFile(text + "5\n", "x.cfg"); },
                           {"x.cfg", "unexpected values"});
    }
    SECTION("what the legacy format cannot hold") {
        Tool cap;
        cap.shape = ToolShape::Capsule;
        cap.radius = 1;
        CHECK_THROWS_AS(formatLegacyToolFile({cap}), ConfigError);
    }
}

TEST_CASE("TOML tools: keys, types and values are checked", "[toolfile][errors]") {
    const auto tools = parseTomlTools(R"(
[geometry]
surface = "x.stl"

[[tool]]
shape = "cylinder"
operation = "remove"
center = [0, 0.5, 1]
radius = 0.25
length = 2
angles = [0, 0, 90]
blend = 0.01
)",
                                      "case.toml");
    REQUIRE(tools.size() == 1);
    CHECK(tools[0].shape == ToolShape::Cylinder);
    CHECK(tools[0].operation == ToolOperation::Remove);
    CHECK(tools[0].blend == 0.01);
    test::requireError([] { parseTomlTools("[[tool]]\nshape = \"cone\"\nradius = 1\n", "a.toml"); },
                       {"a.toml:line 2", "cone"});
    test::requireError(
        [] { parseTomlTools("[[tool]]\nshape = \"sphere\"\nradius = \"big\"\n", "b.toml"); },
        {"b.toml:line 3", "tool[1].radius", "number"});
    test::requireError(
        [] {
        parseTomlTools("[[tool]]\nshape = \"sphere\"\nradius = 1\ncentre = [0,0,0]\n", "c.toml");
        },
        {"c.toml:line 4", "unknown key 'tool[1].centre'"});
    test::requireError(
        [] { parseTomlTools("[[tool]]\nshape = \"sphere\"\nradius = nan\n", "d.toml"); },
        {"d.toml:line 3", "finite"});
    test::requireError(
        [] {
        parseTomlTools("[[tool]]\nshape = \"sphere\"\ncenter = [0, 0]\nradius = 1\n", "e.toml");
        },
        {"e.toml:line 3", "three numbers"});
    test::requireError([] { parseTomlTools("[[tool]\nshape = \n", "f.toml"); }, {"f.toml:line 1"});
    // Table headers that start with no key character: toml++ 3.3.0 asserted here (found by
    // fuzz_tool_file); its own error must come instead, at the header's line.
    test::requireError([] { parseTomlTools("\n[@tool]\nshape = 1\n", "h.toml"); },
                       {"h.toml:line 2", "bare key"});
    test::requireError(
        [] { parseTomlTools(std::string("[[tool]]\n[\0\0c[tool]]\n", 21), "i.toml"); },
        {"i.toml:line 2"});
    // Characters beyond ASCII: fine in strings and comments; elsewhere, and right after a
    // backslash in a string, toml++ 3.3.0 reached __builtin_unreachable (found by fuzz_ffd), so
    // they are refused first, at their line.
    CHECK(parseTomlTools("# f\xc3\xbcr K\xc3\xbchlung\n[[tool]]\nshape = \"sphere\"\nradius = 1\n"
                         "# \xc3\xa9t\xc3\xa9\n",
                         "a.toml")
              .size() == 1);
    test::requireError(
        [] { parseTomlTools("[[tool]]\nshape = \"sph\xc3\xa8re\"\nradius = 1\n", "b.toml"); },
        {"b.toml:line 2", "sph"});  // inside a string: the tool reader's own error
    test::requireError([] { parseTomlTools("[[tool]]\nshape = \xc3\xbc\n", "c.toml"); },
                       {"c.toml:line 2", "beyond ASCII outside a string"});
    test::requireError([] { parseTomlTools("[[tool]]\nshape = \"sphere\"  \xc3\xbc\n", "e.toml"); },
                       {"e.toml:line 2", "beyond ASCII outside a string"});
    test::requireError(
        [] { parseTomlTools("[[tool]]\nshape = \"\"\"a\\\n \xc3\xbc\"\"\"\n", "d.toml"); },
        {"d.toml:line 3", "right after a backslash"});
    // Multi-line and literal strings, with quotes and hashes inside, pass through to the
    // reader (which then refuses the first unknown key by name, 'bad', at its line 7).
    test::requireError(
        [] {
        parseTomlTools("[[tool]]\nshape = 'sphere'\nradius = 1\nnote = '''a\"#\n\xc3\xbc'''\n"
                       "operation = \"\"\"add\"\"\"\nbad = 1\n",
                       "f.toml");
        },
        {"f.toml:line 7", "tool[1].bad"});
    // A quote glued to a bad value opens no string: toml++ reads on through it (found by
    // fuzz_tool_file), so a character beyond ASCII after it is refused too.
    test::requireError([] { parseTomlTools("[[tool]]\nshape =0\"x\xc5\x83\"\n", "g.toml"); },
                       {"g.toml:line 2", "beyond ASCII outside a string"});
    test::requireError([] { parseTomlTools("[[tool]]\nradius = 25E'x\xef\xba\xbb'\n", "h2.toml"); },
                       {"h2.toml:line 2", "beyond ASCII outside a string"});
    // Arrays of strings and inline tables still open their strings after [ , { and =.
    CHECK_NOTHROW(toml_support::parseDocument(
        "a = [\"\xc3\xbc\", '\xc3\xa9']\nb = {c = \"\xc3\xbc\", d.\"e\" = 1}\n", "i2.toml"));
    // After a dot a quote opens nothing (it may end a number, "-0.\"x" being one bad value), so
    // a dotted quoted key beyond ASCII is refused too: the price of never meeting the bug.
    test::requireError([] { parseTomlTools("[[tool]]\nshape = -0.\"a\xef\xb5\xbf\"\n", "j.toml"); },
                       {"j.toml:line 2", "beyond ASCII outside a string"});
    test::requireError([] { parseTomlTools("[[tool]]\nshape = \"box\"\nradius = 1\n", "g.toml"); },
                       {"g.toml", "length must be positive"});
}

TEST_CASE("document: undo restores the voxels exactly, redo re-applies", "[document]") {
    Document doc;
    Tool base;
    base.shape = ToolShape::Box;
    base.radius = 0.5;
    base.length = 1.0;
    doc.setBase(LevelSet::fromTool(base, 1.0 / 48));
    const double v0 = doc.geometry().volume();
    const std::uint64_t n0 = doc.geometry().activeVoxelCount();

    Tool dab;
    dab.shape = ToolShape::Sphere;
    dab.center = {0.5, 0.1, 0.0};
    dab.radius = 0.15;
    dab.operation = ToolOperation::Add;
    doc.push(dab);
    const double v1 = doc.geometry().volume();
    CHECK(v1 > v0);
    Tool cut;
    cut.shape = ToolShape::Cylinder;
    cut.operation = ToolOperation::Remove;
    cut.radius = 0.1;
    cut.length = 2.0;
    doc.push(cut);
    const double v2 = doc.geometry().volume();
    CHECK(v2 < v1);
    doc.push(OffsetEdit{0.02});
    const double v3 = doc.geometry().volume();
    CHECK(v3 > v2);
    doc.push(SmoothEdit{3, {-0.5, -0.5, -0.5}, 0.2});
    const double v4 = doc.geometry().volume();
    CHECK(doc.appliedCount() == 4);

    REQUIRE(doc.undo());
    CHECK(doc.geometry().volume() == v3);
    REQUIRE(doc.undo());
    CHECK(doc.geometry().volume() == v2);
    REQUIRE(doc.undo());
    CHECK(doc.geometry().volume() == v1);
    REQUIRE(doc.undo());
    CHECK(doc.geometry().volume() == v0);
    CHECK(doc.geometry().activeVoxelCount() == n0);
    CHECK_FALSE(doc.undo());
    REQUIRE(doc.redo());
    CHECK(doc.geometry().volume() == v1);
    doc.goTo(4);
    CHECK(doc.geometry().volume() == v4);
    doc.goTo(2);
    CHECK(doc.geometry().volume() == v2);
    // A new edit drops the redo tail.
    doc.push(dab);
    CHECK(doc.appliedCount() == 3);
    CHECK_FALSE(doc.canRedo());
    // Replay from scratch gives the same voxels as the incremental edits.
    Document replay;
    replay.setBase(LevelSet::fromTool(base, 1.0 / 48));
    replay.pushAll(doc.appliedEdits());
    CHECK(replay.geometry().volume() == doc.geometry().volume());
}

TEST_CASE("document: undo with a tiny memory budget falls back to replay", "[document]") {
    Document doc;
    doc.undoBudgetBytes = 0;
    Tool base;
    base.shape = ToolShape::Sphere;
    base.radius = 0.5;
    doc.setBase(LevelSet::fromTool(base, 1.0 / 32));
    std::vector<double> volumes{doc.geometry().volume()};
    for (int i = 0; i < 4; ++i) {
        Tool dab = base;
        dab.radius = 0.1;
        dab.center = {0.5, 0.1 * i, 0};
        doc.push(dab);
        volumes.push_back(doc.geometry().volume());
    }
    for (int i = 3; i >= 0; --i) {
        REQUIRE(doc.undo());
        CHECK(doc.geometry().volume() == volumes[std::size_t(i)]);
    }
}

TEST_CASE("document: bad edits leave the geometry untouched", "[document][errors]") {
    Document doc;
    Tool t;
    t.shape = ToolShape::Sphere;
    t.radius = 1;
    CHECK_THROWS_WITH(doc.push(t), Catch::Contains("no geometry"));
    doc.setBase(LevelSet::fromTool(t, 0.1));
    const double v = doc.geometry().volume();
    Tool bad = t;
    bad.radius = -1;
    CHECK_THROWS_AS(doc.push(bad), ConfigError);
    Tool missing;
    missing.shape = ToolShape::Surface;
    missing.file = "/nonexistent/fin.stl";
    CHECK_THROWS_AS(doc.push(missing), InputError);
    CHECK(doc.appliedCount() == 0);
    CHECK(doc.geometry().volume() == v);
}

TEST_CASE("document: without a surface the tools are the solid; undo returns to nothing",
          "[document]") {
    // A case without [geometry] but with [[tool]] tables: the base is no solid at all.
    const double kPi = std::acos(-1.0);
    Document doc;
    doc.setBase(LevelSet::withoutSolid(0.05));
    CHECK(doc.geometry().empty());
    Tool cylinder;
    cylinder.shape = ToolShape::Cylinder;
    cylinder.radius = 0.5;
    cylinder.length = 2;
    doc.push(cylinder);
    REQUIRE_FALSE(doc.geometry().empty());
    CHECK_THAT(doc.geometry().volume(), test::NearRel(kPi * 0.25 * 2, 0.02));
    Tool hole = cylinder;
    hole.operation = ToolOperation::Remove;
    hole.radius = 0.25;
    hole.length = 3;
    doc.push(hole);
    CHECK_THAT(doc.geometry().volume(), test::NearRel(kPi * (0.25 - 0.0625) * 2, 0.03));
    REQUIRE(doc.undo());
    REQUIRE(doc.undo());
    CHECK(doc.geometry().empty());
    REQUIRE(doc.redo());
    CHECK_THAT(doc.geometry().volume(), test::NearRel(kPi * 0.25 * 2, 0.02));
}

TEST_CASE("document: surface-file tools are placed and combined", "[document]") {
    test::TempDir dir;
    // A unit cube tool surface, moved by its centre.
    TriMesh cube;
    for (int i = 0; i < 8; ++i)
        cube.vertices.push_back(
            {double(i & 1) - 0.5, double((i >> 1) & 1) - 0.5, double((i >> 2) & 1) - 0.5});
    cube.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                      {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    for (Vec3& v : cube.vertices) v = v * 0.4;
    writeStlBinary(dir.file("fin.stl"), cube);
    Document doc;
    doc.baseDirectory = dir.path().string();
    Tool base;
    base.shape = ToolShape::Sphere;
    base.radius = 0.5;
    doc.setBase(LevelSet::fromTool(base, 1.0 / 50));
    const double v0 = doc.geometry().volume();
    Tool fin;
    fin.shape = ToolShape::Surface;
    fin.file = "fin.stl";  // relative to baseDirectory
    fin.center = {0.6, 0, 0};
    fin.operation = ToolOperation::Add;
    doc.push(fin);
    CHECK(doc.geometry().inside({0.75, 0, 0}));
    // Cube [0.4, 0.8] in x; the sphere occupies x < 0.5 of it.
    CHECK(doc.geometry().volume() > v0 + 0.03);
    REQUIRE(doc.undo());
    CHECK(doc.geometry().volume() == v0);
}

TEST_CASE("document: a live brush stroke is one edit; undo is exact, redo replays it identically",
          "[document][stroke]") {
    Document doc;
    Tool base;
    base.shape = ToolShape::Box;
    base.radius = 0.5;
    base.length = 1.0;
    doc.setBase(LevelSet::fromTool(base, 1.0 / 64));
    const double v0 = doc.geometry().volume();
    doc.beginStroke(StrokeEdit::Brush::Add, 0.06, 1.0);
    for (int i = 0; i < 6; ++i) doc.extendStroke({0.5, -0.3 + 0.1 * i, 0.1});
    doc.endStroke();
    REQUIRE(doc.appliedCount() == 1);
    const double v1 = doc.geometry().volume();
    CHECK(v1 > v0 + 0.5 * 3.14159 * 0.06 * 0.06 * 0.5 * 0.5);  // at least half a capsule sticks out
    doc.beginStroke(StrokeEdit::Brush::Remove, 0.05, 1.0);
    for (int i = 0; i < 4; ++i) doc.extendStroke({-0.5, 0.1 * i, -0.1});
    doc.endStroke();
    const double v2 = doc.geometry().volume();
    CHECK(v2 < v1);
    doc.beginStroke(StrokeEdit::Brush::Smooth, 0.1, 0.5);
    doc.extendStroke({0.5, 0.5, 0.5});
    doc.endStroke();
    const double v3 = doc.geometry().volume();
    CHECK(v3 < v2);  // the corner is rounded
    CHECK(doc.appliedCount() == 3);
    REQUIRE(doc.undo());
    CHECK(doc.geometry().volume() == v2);
    REQUIRE(doc.undo());
    CHECK(doc.geometry().volume() == v1);
    REQUIRE(doc.undo());
    CHECK(doc.geometry().volume() == v0);
    doc.goTo(3);
    CHECK(doc.geometry().volume() == v3);
    // An empty stroke leaves no edit.
    doc.beginStroke(StrokeEdit::Brush::Add, 0.05, 0.5);
    doc.endStroke();
    CHECK(doc.appliedCount() == 3);
    const auto* stroke = std::get_if<StrokeEdit>(&doc.allEdits()[0]);
    REQUIRE(stroke);
    CHECK(stroke->points.size() == 6);
}
