// Morph mode of the application without a window: the pictures it builds (crystal cut, walls,
// lattice), control-point picking and dragging, the background morph, export and FFD files.
#include "support/TestSupport.h"

#include "app/gui/MorphView.h"
#include "app/gui/Script.h"
#include "app/gui/Viewer.h"
#include "engine/core/Error.h"
#include "engine/geometry/LevelSet.h"
#include "engine/io/MeshIO.h"
#include "engine/io/SurfaceIO.h"

#include <chrono>
#include <filesystem>
#include <thread>

using namespace flowsculpt;
using namespace flowsculpt::gui;
namespace fs = std::filesystem;

namespace {

const std::string kMorphData = std::string(FLOWSCULPT_SOURCE_DIR) + "/tests/data/morph/";

/// Volume enclosed by a triangle batch (divergence theorem; outward winding gives +).
double enclosedVolume(const render::SurfaceBatch& b) {
    double v = 0;
    auto p = [&](std::uint32_t i) {
        return Vec3{b.positions[3 * i], b.positions[3 * i + 1], b.positions[3 * i + 2]};
    };
    for (std::size_t t = 0; t + 2 < b.indices.size(); t += 3)
        v += dot(p(b.indices[t]), cross(p(b.indices[t + 1]), p(b.indices[t + 2]))) / 6.0;
    return v;
}

double triangleArea(const render::SurfaceBatch& b) {
    double a = 0;
    auto p = [&](std::uint32_t i) {
        return Vec3{b.positions[3 * i], b.positions[3 * i + 1], b.positions[3 * i + 2]};
    };
    for (std::size_t t = 0; t + 2 < b.indices.size(); t += 3)
        a += 0.5 * length(cross(p(b.indices[t + 1]) - p(b.indices[t]),
                                p(b.indices[t + 2]) - p(b.indices[t])));
    return a;
}

struct MorphFixture {
    test::TempDir dir;
    render::MockRenderer mock;
    Viewer viewer{&mock};
    std::string mesh = dir.file("blade.msh");
    MorphFixture() {
        // A copy, so no pointer file next to the fixture is read or written.
        fs::copy_file(kMorphData + "blade.msh", mesh);
        viewer.resize(1000, 700);
    }
    std::size_t errors() const {
        std::size_t n = 0;
        for (const Message& m : viewer.messages) n += m.level == Message::Level::Error;
        return n;
    }
    std::string lastError() const {
        for (auto it = viewer.messages.rbegin(); it != viewer.messages.rend(); ++it)
            if (it->level == Message::Level::Error) return it->text;
        return {};
    }
};

}  // namespace

TEST_CASE("morph view: the crystal cut is the closed set of cells the plane passes through",
          "[morph-view]") {
    const app::MorphMesh m = app::openMorphMesh(kMorphData + "channel.msh");
    std::vector<double> volume;
    std::vector<Vec3> centre;
    cellGeometry(m.mesh, volume, centre);
    Aabb box;
    for (const Vec3& p : m.mesh.points) box.expand(p);
    for (int axis = 0; axis < 3; ++axis) {
        const double coordinate = box.min[axis] + 0.37 * box.extent()[axis];
        // Brute force: cells with nodes on both sides of (or on) the plane.
        double expectedVolume = 0;
        std::size_t expectedCells = 0;
        for (std::int32_t c = 0; c < m.mesh.cellCount; ++c) {
            double lo = 1e300, hi = -1e300;
            for (int n = 0; n < m.shapes.nodeCount(c); ++n) {
                const double x = m.mesh.points[std::size_t(m.shapes.cellNodes(c)[n])][axis];
                lo = std::min(lo, x), hi = std::max(hi, x);
            }
            if (lo <= coordinate && coordinate <= hi)
                ++expectedCells, expectedVolume += volume[std::size_t(c)];
        }
        std::vector<double> values(std::size_t(m.mesh.cellCount), 0.5);
        render::LineSet edges;
        std::size_t cut = 0;
        const render::SurfaceBatch b =
            crystalCut(m.mesh, m.faces, m.mesh.points, axis, coordinate, values, &edges, &cut);
        CAPTURE(axis);
        CHECK(cut == expectedCells);
        CHECK(expectedCells > 0);
        // Outward-wound and closed: the enclosed volume is the cells' volume.
        CHECK_THAT(enclosedVolume(b), test::NearRel(expectedVolume, 1e-6) /* float vertices */);
        CHECK(b.scalars.size() * 3 == b.positions.size());
        for (float s : b.scalars) CHECK(s == 0.5f);
        CHECK(edges.segments() > 0);
    }
    // A plane outside the mesh cuts nothing.
    std::size_t cut = 1;
    const render::SurfaceBatch none =
        crystalCut(m.mesh, m.faces, m.mesh.points, 0, box.max.x + 1.0, {}, nullptr, &cut);
    CHECK(cut == 0);
    CHECK(none.indices.empty());
}

TEST_CASE("morph view: patches, lattice lines and control-point picking", "[morph-view]") {
    const app::MorphMesh m = app::openMorphMesh(kMorphData + "channel.msh");
    // The wall patch drawn is the patch: its area, one scalar per node.
    const int bottom = m.mesh.findPatch("bottom");
    REQUIRE(bottom >= 0);
    double area = 0;
    for (std::int64_t f = m.mesh.patches[std::size_t(bottom)].start;
         f < m.mesh.patches[std::size_t(bottom)].start + m.mesh.patches[std::size_t(bottom)].size;
         ++f) {
        Vec3 s, c;
        faceGeometry(m.mesh, f, s, c);
        area += length(s);
    }
    std::vector<double> nodeValues(m.mesh.points.size(), 1.25);
    const render::SurfaceBatch walls = patchBatch(m.mesh, m.mesh.points, {"bottom"}, nodeValues);
    CHECK_THAT(triangleArea(walls), test::NearRel(area, 1e-6));  // float vertices
    for (float s : walls.scalars) CHECK(s == 1.25f);
    CHECK(patchBatch(m.mesh, m.mesh.points, {"no-such-patch"}, nodeValues).indices.empty());

    morph::FfdBox box = latticeAround(m.mesh, {"bottom"}, {4, 3, 2});
    CHECK(box.resolution == std::array<int, 3>{4, 3, 2});
    // Every wall node lies inside the new lattice.
    const std::int64_t start = m.mesh.patches[std::size_t(bottom)].start;
    for (std::int64_t f = start; f < start + m.mesh.patches[std::size_t(bottom)].size; ++f)
        for (int i = 0; i < m.mesh.facePointCount(f); ++i) {
            Vec3 stu;
            REQUIRE(box.invert(m.mesh.points[std::size_t(m.mesh.face(f)[i])], stu));
            CHECK(morph::FfdBox::inside(stu, 0.0));
        }
    test::requireError<ConfigError>(
        [&] {
        latticeAround(m.mesh, {"no-such-patch"}, {3, 3, 3});
        },
        {"no-such-patch"});

    box.setDelta({1, 1, 0}, Vec3{0, 0.05, 0});
    const render::LineSet lines = latticeLines(box, ControlIndex{2, 0, 1});
    CHECK(lines.points() == 24);
    CHECK(lines.segments() == std::size_t(3 * 3 * 2 + 4 * 2 * 2 + 4 * 3 * 1));
    CHECK(lines.onTop);
    // Point colours: the selected one yellow, the moved one orange, the rest white.
    auto colourOf = [&](int i, int j, int k) {
        // Lattice order, the selected point (2, 0, 1) moved to the end.
        std::size_t p = std::size_t((k * 3 + j) * 4 + i);
        if (ControlIndex{i, j, k} == ControlIndex{2, 0, 1})
            p = 23;
        else if (p > std::size_t((1 * 3 + 0) * 4 + 2))
            --p;
        return glm::vec4(lines.pointColours[4 * p], lines.pointColours[4 * p + 1],
                         lines.pointColours[4 * p + 2], lines.pointColours[4 * p + 3]);
    };
    CHECK(colourOf(2, 0, 1).b < 0.5f);
    CHECK(colourOf(1, 1, 0).g < 0.7f);
    CHECK(colourOf(0, 0, 0).b > 0.9f);
    // The moved control point is drawn where it moved to.
    const Vec3 moved = controlPosition(box, {1, 1, 0});
    CHECK_THAT(moved.y, test::NearRel(box.controlPoint(1, 1, 0).y + 0.05, 1e-12));

    Camera cam;
    cam.width = 800, cam.height = 600;
    Aabb bounds;
    for (const Vec3& p : m.mesh.points) bounds.expand(p);
    cam.frame(bounds);
    glm::dvec2 px;
    REQUIRE(cam.project(toGlm(moved), px));
    const auto picked = pickControlPoint(box, cam, px.x + 3, px.y - 2);
    REQUIRE(picked);
    CHECK(*picked == ControlIndex{1, 1, 0});
    CHECK_FALSE(pickControlPoint(box, cam, -500, -500));
}

TEST_CASE(
    "morph view: open a mesh and an FFD file, drag a control point, the morph re-runs, export",
    "[morph-view][viewer]") {
    MorphFixture f;
    Viewer& v = f.viewer;
    v.open(f.mesh, true);
    v.update();
    REQUIRE(v.morph());
    CHECK(v.mode == Mode::Morph);
    CHECK_FALSE(v.hasGeometry());
    // An FFD file with its walls: the layers are flagged, the morph runs.
    v.openFfd(kMorphData + "blade_fillet.toml", true);
    CHECK(f.errors() == 0);
    MorphState& m = *v.morph();
    REQUIRE(m.result);
    CHECK(m.resultVersion == m.boxVersion);
    CHECK(m.mesh->layers.countPerLevel().size() == 5);
    CHECK(m.result->quality.negativeCells == 0);
    double worst = 0;
    for (double d : m.result->delta) worst = std::max(worst, d);
    CHECK(worst <= 2.0);
    CHECK(m.movedControlPoints() == 9);
    v.render();
    REQUIRE(f.mock.lines.count(1));
    CHECK(f.mock.lines[1].points() == 5 * 5 * 3);
    CHECK(f.mock.triangles() > 0);  // the walls
    CHECK(f.mock.lastFrame.colour == render::ColourMode::Field);
    CHECK(f.mock.lastFrame.fieldMax == 2.0f);

    // The crystal cut at the slice plane.
    v.slice.visible = true;
    v.slice.axis = 2;
    v.slice.position = 0.5;
    v.markSliceChanged();
    const std::size_t wallTriangles = f.mock.triangles();
    v.render();
    CHECK(v.morphCutCells() > 100);
    CHECK(f.mock.triangles() > wallTriangles);
    CHECK(f.mock.lines.count(0));

    // Drag control point (4, 4, 2) on screen: it moves in the view plane, and on release the
    // morph runs again from the new lattice.
    const ControlIndex corner{4, 4, 2};
    const Vec3 before = controlPosition(m.box, corner);
    glm::dvec2 px;
    REQUIRE(v.camera.project(toGlm(before), px));
    const std::uint64_t versionBefore = m.boxVersion;
    v.mouseMove(px.x, px.y);
    v.mouseButton(MouseButton::Left, true, {});
    REQUIRE(m.selected);
    CHECK(*m.selected == corner);
    for (int s = 1; s <= 5; ++s) v.mouseMove(px.x + 4 * s, px.y);
    v.mouseButton(MouseButton::Left, false, {});
    const Vec3 after = controlPosition(m.box, corner);
    const Vec3 moved = after - before;
    CHECK(length(moved) > 0);
    // In the view plane: no component along the view direction, and to the right on screen.
    CHECK(std::fabs(dot(moved, fromGlm(v.camera.forward()))) <= 1e-12 * length(moved) + 1e-15);
    CHECK(dot(moved, fromGlm(v.camera.right())) > 0);
    CHECK(m.boxVersion > versionBefore);
    CHECK(m.movedControlPoints() == 10);
    while (v.busy() || m.pending) v.waitForJob(), v.update();
    CHECK(m.resultVersion == m.boxVersion);
    CHECK(f.errors() == 0);
    // The camera did not orbit while the point was dragged.
    glm::dvec2 again;
    REQUIRE(v.camera.project(toGlm(after), again));
    CHECK_THAT(again.x, test::Near(px.x + 20, 1e-6, 0));

    // Del puts the selected point back.
    v.key(Key::Delete, {});
    while (v.busy() || m.pending) v.waitForJob(), v.update();
    CHECK(m.movedControlPoints() == 9);
    CHECK(m.box.deltaAt(corner) == Vec3{});

    // Export: the morphed mesh reads back with the morph's points; quality.vtu, report.json,
    // and the lattice as an FFD file that reads back the same.
    const std::string out = f.dir.file("out");
    v.exportMorph(out, {"fluent", "vtu"});
    CHECK(f.errors() == 0);
    const VolumeMesh written = readMesh(out + "/mesh.msh");
    REQUIRE(written.points.size() == m.result->points.size());
    CHECK(written.facePoints == m.mesh->mesh.facePoints);
    double maxError = 0;
    for (std::size_t i = 0; i < written.points.size(); ++i)
        maxError = std::max(maxError, length(written.points[i] - m.result->points[i]));
    CHECK(maxError < 1e-12);
    CHECK(fs::exists(out + "/mesh.vtu"));
    CHECK(fs::exists(out + "/quality.vtu"));
    CHECK(test::readText(out + "/report.json").find("worst_delta_rpi") != std::string::npos);
    const morph::FfdBox back = morph::readFfdFile(out + "/ffd.toml");
    CHECK(back.moves.size() == m.box.moves.size());
    for (const morph::FfdMove& mv : m.box.moves)
        CHECK(back.deltaAt(mv.index) == m.box.deltaAt(mv.index));
    CHECK(back.walls == m.walls);
    CHECK(back.origin == m.box.origin);
    CHECK(back.edges == m.box.edges);

    // Numbers typed in the panel go the same way.
    v.setControlDelta({2, 2, 2}, Vec3{0, 0, 0.001});
    while (v.busy() || m.pending) v.waitForJob(), v.update();
    CHECK(m.movedControlPoints() == 10);
    CHECK(m.resultVersion == m.boxVersion);
}

TEST_CASE("morph view: a running morph can be cancelled; the next one runs", "[morph-view][jobs]") {
    MorphFixture f;
    Viewer& v = f.viewer;
    v.open(f.mesh, true);
    REQUIRE(v.morph());
    v.openFfd(kMorphData + "blade_fillet.toml");  // starts the morph in the background
    CHECK(v.busy());
    v.job.cancel();
    v.waitForJob();
    CHECK_FALSE(v.busy());
    CHECK(f.lastError().find("cancelled") != std::string::npos);
    CHECK_FALSE(v.morph()->result);
    v.runMorph(true);
    REQUIRE(v.morph()->result);
    CHECK(v.morph()->result->quality.negativeCells == 0);
    CHECK(v.morph()->resultVersion == v.morph()->boxVersion);
}

TEST_CASE("morph view: wrong order, bad files and bad values become messages",
          "[morph-view][errors]") {
    MorphFixture f;
    Viewer& v = f.viewer;
    // An FFD file with no mesh open.
    v.openFfd(kMorphData + "blade_fillet.toml", true);
    CHECK(f.errors() == 1);
    CHECK(f.lastError().find("volume mesh") != std::string::npos);
    // A broken mesh file.
    test::writeText(f.dir.file("broken.msh"), "(0 \"truncated\")\n(10 (0 1 ");
    v.open(f.dir.file("broken.msh"), true);
    CHECK(f.errors() == 2);
    CHECK_FALSE(v.morph());
    v.open(f.mesh, true);
    REQUIRE(v.morph());
    // A broken FFD file names the file and the key; the mesh stays open.
    test::writeText(
        f.dir.file("bad_ffd.toml"),
        "origin = [0, 0, 0]\nedges = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nresolution = [3, 3, 1]\n");
    v.open(f.dir.file("bad_ffd.toml"), true);
    CHECK(f.errors() == 3);
    CHECK(f.lastError().find("bad_ffd.toml") != std::string::npos);
    CHECK(f.lastError().find("resolution") != std::string::npos);
    CHECK(v.morph());
    CHECK_FALSE(v.morph()->hasBox);
    // Morphing with no lattice, moving a point with no lattice.
    v.runMorph(true);
    CHECK(f.errors() == 4);
    v.setControlDelta({0, 0, 0}, Vec3{1, 0, 0});
    CHECK(f.errors() == 5);
    // A new lattice round the blade, then a NaN displacement and an index off the lattice.
    v.morph()->walls = {"blade"};
    v.newLattice({3, 3, 2}, {});
    REQUIRE(v.morph()->hasBox);
    v.morph()->settings.autoRun = false;
    v.setControlDelta({1, 1, 0}, Vec3{std::nan(""), 0, 0});
    CHECK(f.errors() == 6);
    v.setControlDelta({5, 1, 0}, Vec3{0.001, 0, 0});
    CHECK(f.errors() == 7);
    CHECK(v.morph()->movedControlPoints() == 0);
    // Export to an unknown format writes nothing.
    v.exportMorph(f.dir.file("never"), {"stl"});
    CHECK(f.errors() == 8);
    CHECK_FALSE(fs::exists(f.dir.file("never")));
    // Opening a surface closes the morph mode.
    Tool t;
    t.shape = ToolShape::Sphere;
    t.radius = 0.5;
    writeStlBinary(f.dir.file("s.stl"), LevelSet::fromTool(t, 1.0 / 16).extractSurface());
    v.open(f.dir.file("s.stl"), true);
    CHECK_FALSE(v.morph());
    CHECK(v.hasGeometry());
    CHECK(f.mock.lines.empty());
    CHECK(v.mode != Mode::Morph);
}

TEST_CASE("morph view: a scripted morph session", "[morph-view][script]") {
    MorphFixture f;
    const std::string ffd = f.dir.file("bend.toml");
    // The paper's bent blade with the endwalls moving along (the FFD file says so).
    std::string text = test::readText(kMorphData + "blade_bend.toml");
    text.replace(text.find("walls = [\"blade\"]"), std::string("walls = [\"blade\"]").size(),
                 "walls = [\"blade\"]\nmoving = [\"hub\", \"tip\"]");
    test::writeText(ffd, text);
    // No time limit on the tabu search: its result must not depend on the machine's speed (a
    // sanitizer build, eight times slower, stopped it at its default 10 s with dRPI 2.68).
    const std::string script =
        "open " + f.mesh + "\nwait-idle\nmorph optimise-seconds 0\nopen " + ffd +
        "\nwait-idle\nexpect morph-moved 8\nexpect morph-negative 0\n"
        "expect morph-worst-below 2.0001\nmorph select 3 2 1\nmorph delta 0 "
        "0.002 0\nexpect morph-moved 9\n"
        "expect morph-negative 0\nmorph save-ffd " +
        f.dir.file("saved.toml") + "\nmorph export " + f.dir.file("out") + "\n";
    const auto commands = parseScript(script, "morph.txt");
    REQUIRE(commands.size() == 14);
    ScriptRunner runner(commands, "morph.txt");
    int w = 1000, h = 700;
    bool resize = false;
    // Frames as the window would draw them, until the script ends (with a generous limit).
    int frames = 0;
    const auto start = std::chrono::steady_clock::now();
    for (; runner.step(f.viewer, w, h, resize) &&
           std::chrono::steady_clock::now() - start <
               std::chrono::duration<double>(300 * test::timeScale());
         ++frames) {
        f.viewer.update();
        f.viewer.render();
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    CHECK(frames > 1);
    CHECK_FALSE(runner.failed());
    CHECK(f.errors() == 0);
    CHECK(fs::exists(f.dir.file("out") + "/mesh.msh"));
    const morph::FfdBox saved = morph::readFfdFile(f.dir.file("saved.toml"));
    CHECK(saved.moving == std::vector<std::string>{"hub", "tip"});
    CHECK(saved.deltaAt({3, 2, 1}) == Vec3{0, 0.002, 0});
    // Script errors are caught before anything runs.
    test::requireError<InputError>([] { parseScript("morph\n", "s.txt"); }, {"s.txt", "1"});
}
