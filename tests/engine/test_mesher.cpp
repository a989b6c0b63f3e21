// Octree mesher: exact counts, volumes against analytic values, mesh properties, periodic
// matching, voids, budgets, and the case file.
#include "support/TestSupport.h"

#include "engine/core/Error.h"
#include "engine/core/Progress.h"
#include "engine/geometry/LevelSet.h"
#include "engine/mesh/OctreeMesher.h"

#include <cmath>
#include <map>

using namespace flowsculpt;

namespace {

constexpr double kPi = 3.14159265358979323846;

LevelSet sphere(Vec3 c, double r, double h) {
    Tool t;
    t.shape = ToolShape::Sphere;
    t.center = c;
    t.radius = r;
    return LevelSet::fromTool(t, h);
}

MesherSettings unitBox(int n, int levels, int buffer = 1) {
    MesherSettings s;
    s.domain.min = {0, 0, 0};
    s.domain.max = {1, 1, 1};
    s.cells = {n, n, n};
    s.levels = levels;
    s.buffer = buffer;
    return s;
}

/// The properties every generated mesh must have.
void requireValidMesh(const OctreeMesh& m) {
    const VolumeMesh& mesh = m.mesh;
    const MeshCheck check = checkMesh(mesh, 1e-12);
    INFO("first problem: " << check.firstProblem);
    CHECK(check.ok());
    CHECK(check.worstClosedness <= 1e-12);
    CHECK(check.unusedPoints == 0);
    // 2:1 balance across every internal face.
    std::int64_t unbalanced = 0;
    for (std::int64_t f = 0; f < mesh.internalFaceCount(); ++f)
        unbalanced += std::abs(int(m.level[std::size_t(mesh.owner[std::size_t(f)])]) -
                               int(m.level[std::size_t(mesh.neighbour[std::size_t(f)])])) > 1;
    CHECK(unbalanced == 0);
    CHECK(std::int64_t(m.level.size()) == mesh.cellCount);
    CHECK(m.fluidCells + m.solidCells == mesh.cellCount);
}

double fluidVolume(const OctreeMesh& m) {
    std::vector<double> v;
    std::vector<Vec3> c;
    cellGeometry(m.mesh, v, c);
    double sum = 0;
    for (std::size_t i = 0; i < v.size(); ++i)
        if (!m.solid[i]) sum += v[i];
    return sum;
}

}  // namespace

TEST_CASE("empty box: exact cell, face and point counts", "[mesher]") {
    const LevelSet far = sphere({10, 10, 10}, 0.5, 0.05);  // nothing inside the domain
    MesherSettings s = unitBox(1, 3);
    s.cells = {3, 4, 5};
    const OctreeMesh m = buildOctreeMesh(far, s);
    requireValidMesh(m);
    CHECK(m.mesh.cellCount == 60);
    CHECK(m.mesh.pointCount() == 4 * 5 * 6);
    CHECK(m.mesh.internalFaceCount() == 2 * 4 * 5 + 3 * 3 * 5 + 3 * 4 * 4);
    CHECK(m.mesh.faceCount() - m.mesh.internalFaceCount() == 2 * (4 * 5 + 3 * 5 + 3 * 4));
    CHECK(m.solidCells == 0);
    CHECK(m.voids.empty());
    for (const BoundaryPatch& p : m.mesh.patches) CHECK(p.size > 0);

    // One base cell refined once by a box: 7 + 8 cells, 27 + 19 points, 33 + 33 faces.
    MesherSettings r = unitBox(2, 1);
    r.refine.push_back({Aabb{{0.01, 0.01, 0.01}, {0.2, 0.2, 0.2}}, 1});
    const OctreeMesh mr = buildOctreeMesh(far, r);
    requireValidMesh(mr);
    CHECK(mr.mesh.cellCount == 15);
    CHECK(mr.mesh.pointCount() == 46);
    CHECK(mr.mesh.internalFaceCount() == 33);
    CHECK(mr.mesh.faceCount() == 66);
    // The coarse neighbours of the refined cell are polyhedra with hanging points handled:
    // a coarse face against four fine cells became four faces.
    std::map<int, int> facesPerCell;
    for (std::int64_t f = 0; f < mr.mesh.faceCount(); ++f) {
        ++facesPerCell[mr.mesh.owner[std::size_t(f)]];
        if (f < mr.mesh.internalFaceCount()) ++facesPerCell[mr.mesh.neighbour[std::size_t(f)]];
    }
    int nine = 0;
    for (const auto& [c, n] : facesPerCell) nine += n == 9;
    CHECK(nine == 3);
}

TEST_CASE("sphere in a box: fluid volume converges to the analytic value", "[mesher]") {
    const double r = 0.3;
    const double exact = 1.0 - 4.0 / 3.0 * kPi * r * r * r;
    double previous = 1e9;
    for (int levels = 1; levels <= 3; ++levels) {
        const double h = 1.0 / 8 / (1 << levels);
        const OctreeMesh m = buildOctreeMesh(sphere({0.5, 0.5, 0.5}, r, h), unitBox(8, levels));
        requireValidMesh(m);
        const double err = std::fabs(fluidVolume(m) - exact) / exact;
        INFO("levels " << levels << " cells " << m.mesh.cellCount << " rel. error " << err);
        CHECK(err < previous);
        previous = err;
        CHECK(m.cutCells > 0);
        CHECK(m.cellsPerLevel.back() > 0);
    }
    CHECK(previous < 0.003);
}

TEST_CASE("refinement follows the surface with buffer layers and boxes", "[mesher]") {
    const double h = 1.0 / 64;
    const OctreeMesh m = buildOctreeMesh(sphere({0.5, 0.5, 0.5}, 0.25, h), unitBox(4, 3, 2));
    requireValidMesh(m);
    std::vector<double> vol;
    std::vector<Vec3> centre;
    cellGeometry(m.mesh, vol, centre);
    // Every cell the surface cuts is at the finest level. Finest cells come from cut cells of
    // level 2 grown by `buffer` cells: none lies farther than (buffer + 1) level-2 diagonals.
    const double level2 = 0.25 / 4;
    std::int64_t finest = 0, nearFinest = 0;
    for (std::size_t c = 0; c < vol.size(); ++c) {
        const double d = std::fabs(length(centre[c] - Vec3{0.5, 0.5, 0.5}) - 0.25);
        if (m.cut[c]) CHECK(int(m.level[c]) == 3);
        if (int(m.level[c]) == 3) {
            ++finest;
            CHECK(d <= 3 * std::sqrt(3.0) * level2);
            nearFinest += d <= 1.5 * level2;
        }
    }
    // ... and the band is really `buffer` cells thick (not only the cut layer).
    CHECK(finest > 2 * nearFinest / 3);
    CHECK(m.cellsPerLevel[2] > 0);
}

TEST_CASE("a refinement box finer than the surface's level is honoured; an empty level set "
          "meshes the box",
          "[mesher]") {
    // levels = 1 at the surface, a box asking for level 3: its cells reach level 3, the rest
    // of the domain stays at or below the level the 2:1 balance needs around it.
    const double h = 1.0 / 64;
    MesherSettings s = unitBox(4, 1, 1);
    const Aabb box{{0.6, 0.6, 0.6}, {0.9, 0.9, 0.9}};
    s.refine.push_back({box, 3});
    CHECK(s.finestLevel() == 3);
    const OctreeMesh m = buildOctreeMesh(sphere({0.3, 0.3, 0.3}, 0.15, h), s);
    requireValidMesh(m);
    REQUIRE(m.cellsPerLevel.size() == 4);
    CHECK(m.cellsPerLevel[3] > 0);
    std::vector<double> vol;
    std::vector<Vec3> centre;
    cellGeometry(m.mesh, vol, centre);
    const double level3 = 0.25 / 8;
    for (std::size_t c = 0; c < vol.size(); ++c) {
        const bool inside = box.padded(level3).contains(centre[c]);
        if (int(m.level[c]) == 3) CHECK(inside);
        // Within the box every cell is at level 3 (the box covers whole level-2 cells there).
        if (box.padded(-level3).contains(centre[c])) CHECK(int(m.level[c]) == 3);
        // The sphere's cut cells stay at the surface's level.
        if (m.cut[c]) CHECK(int(m.level[c]) == 1);
    }
    // The lattice's limit counts the box's level: 2^3 times the cells must stay below 2^21 - 1.
    MesherSettings tooFine = unitBox(300000, 0, 1);
    tooFine.refine.push_back({box, 3});
    CHECK_THROWS_AS(tooFine.validate(), ConfigError);
    // No solid at all: the box alone, every cell fluid.
    const OctreeMesh empty = buildOctreeMesh(LevelSet::withoutSolid(h), unitBox(4, 2, 1));
    requireValidMesh(empty);
    CHECK(empty.mesh.cellCount == 64);
    CHECK(empty.solidCells == 0);
    CHECK(empty.cutCells == 0);
}

TEST_CASE("parts of box faces as patches: faces by their centre, later entries win",
          "[mesher][patches]") {
    const LevelSet nothing = LevelSet::withoutSolid(0.05);
    MesherSettings s = unitBox(4, 0, 1);
    s.patchNames[YMin] = "bottom";
    // Symmetry ahead of a plate that starts at x = 0.25: "ahead" over the whole face first,
    // then the wall over x >= 0.25, which wins where both hold a face's centre.
    s.facePatches.push_back({"ahead", "symmetry", YMin, Aabb{{-1, 0, -1}, {2, 0, 2}}});
    s.facePatches.push_back({"plate_wall", "wall", YMin, Aabb{{0.25, 0, -1}, {2, 0, 2}}});
    const OctreeMesh m = buildOctreeMesh(nothing, s);
    requireValidMesh(m);
    std::map<std::string, const BoundaryPatch*> byName;
    for (const BoundaryPatch& p : m.mesh.patches) byName[p.name] = &p;
    REQUIRE(byName.count("ahead"));
    REQUIRE(byName.count("plate_wall"));
    // 4 x 4 faces on ymin, centres at x = 0.125 (ahead) and 0.375, 0.625, 0.875 (the wall).
    CHECK(byName["ahead"]->size == 4);
    CHECK(byName["plate_wall"]->size == 12);
    CHECK(byName["plate_wall"]->type == "wall");
    CHECK(byName["bottom"]->size == 0);
    for (std::int64_t f = byName["ahead"]->start; f < byName["ahead"]->start + 4; ++f) {
        Vec3 area, centre;
        faceGeometry(m.mesh, f, area, centre);
        CHECK(centre.x < 0.25);
        CHECK(centre.y == 0.0);
    }
    // A periodic face holds no patch; a rectangle off its face is refused.
    MesherSettings periodic = s;
    periodic.periodic.push_back({YMin, YMax});
    CHECK_THROWS_AS(periodic.validate(), ConfigError);
    MesherSettings outside = unitBox(4, 0, 1);
    outside.facePatches.push_back({"off", "patch", YMin, Aabb{{2, 0, 2}, {3, 0, 3}}});
    CHECK_THROWS_AS(outside.validate(), ConfigError);
}

TEST_CASE("periodic pairs: both faces refined alike, faces match one to one",
          "[mesher][periodic]") {
    // A sphere near ymin only: its periodic image must refine ymax too.
    const double h = 1.0 / 64;
    MesherSettings s = unitBox(4, 2, 1);
    s.periodic.push_back({YMin, YMax});
    s.patchNames[YMin] = "low";
    s.patchNames[YMax] = "high";
    const OctreeMesh m = buildOctreeMesh(sphere({0.5, 0.05, 0.5}, 0.2, h), s);
    requireValidMesh(m);
    const VolumeMesh& mesh = m.mesh;
    const BoundaryPatch& a = mesh.patches[std::size_t(mesh.findPatch("low"))];
    const BoundaryPatch& b = mesh.patches[std::size_t(mesh.findPatch("high"))];
    CHECK(a.type == "cyclic");
    CHECK(a.neighbourPatch == "high");
    REQUIRE(a.size == b.size);
    CHECK(a.size > 16);  // refined beyond the 4x4 base faces
    for (std::int64_t k = 0; k < a.size; ++k) {
        Vec3 sa, ca, sb, cb;
        faceGeometry(mesh, a.start + k, sa, ca);
        faceGeometry(mesh, b.start + k, sb, cb);
        CHECK_THAT(cb.y - ca.y, test::Near(1.0, 1e-12, 0));
        CHECK_THAT(cb.x - ca.x, test::Near(0.0, 1e-12, 0));
        CHECK_THAT(cb.z - ca.z, test::Near(0.0, 1e-12, 0));
        CHECK_THAT(length(sa), test::Near(length(sb), 1e-15, 1e-12));
        CHECK(sa.y < 0);
        CHECK(sb.y > 0);
    }
    // The fluid export turns cyclic faces against the solid into walls, keeping the pairs.
    const VolumeMesh fluid = fluidRegion(m);
    const BoundaryPatch& fa = fluid.patches[std::size_t(fluid.findPatch("low"))];
    const BoundaryPatch& fb = fluid.patches[std::size_t(fluid.findPatch("high"))];
    CHECK(fa.size == fb.size);
    CHECK(checkMesh(fluid).ok());
}

TEST_CASE("periodic shifts: one period each way along every periodic axis", "[mesher][periodic]") {
    MesherSettings s = unitBox(4, 2, 1);
    s.domain.max = {1, 2, 1};
    CHECK(periodicShifts(s).empty());
    s.periodic.push_back({YMin, YMax});
    const std::vector<Vec3> shifts = periodicShifts(s);
    REQUIRE(shifts.size() == 2);
    CHECK(shifts[0] == Vec3{0, -2, 0});
    CHECK(shifts[1] == Vec3{0, 2, 0});
}

TEST_CASE("a fluid pocket inside the solid is reported and left out", "[mesher][voids]") {
    // A hollow ball: solid shell between r = 0.2 and r = 0.35.
    const double h = 1.0 / 64;
    LevelSet shell = sphere({0.5, 0.5, 0.5}, 0.35, h);
    shell.combine(sphere({0.5, 0.5, 0.5}, 0.2, h), ToolOperation::Remove);
    const OctreeMesh m = buildOctreeMesh(shell, unitBox(8, 2));
    requireValidMesh(m);
    REQUIRE(m.voids.size() == 1);
    CHECK_THAT(m.voids[0].volume, test::NearRel(4.0 / 3.0 * kPi * 0.008, 0.1));
    CHECK(length(m.voids[0].point - Vec3{0.5, 0.5, 0.5}) < 0.2);
    CHECK(m.mesh.findPatch("void") >= 0);
    // With a seed inside the pocket, the pocket is the fluid and the outside is the void.
    MesherSettings s = unitBox(8, 2);
    s.seed = Vec3{0.5, 0.5, 0.5};
    const OctreeMesh inner = buildOctreeMesh(shell, s);
    REQUIRE(inner.voids.size() == 1);
    CHECK(inner.voids[0].volume > 0.5);
    // A seed in the solid is an error.
    s.seed = Vec3{0.5, 0.5, 0.5 + 0.27};
    CHECK_THROWS_WITH(buildOctreeMesh(shell, s),
                      Catch::Contains("seed") && Catch::Contains("inside the solid"));
}

/// A cylinder along z (the tool's axis turned by 90 degrees about x).
Tool zCylinder(const Vec3& center, double radius, double length) {
    Tool cyl;
    cyl.shape = ToolShape::Cylinder;
    cyl.center = center;
    cyl.radius = radius;
    cyl.length = length;
    cyl.angles = {90, 0, 0};
    return cyl;
}

TEST_CASE("geometry crossing the domain box is cut by it", "[mesher]") {
    // A cylinder spanning the channel in z, sticking out of both z faces.
    const double h = 1.0 / 64;
    const OctreeMesh m =
        buildOctreeMesh(LevelSet::fromTool(zCylinder({0.5, 0.5, 0.5}, 0.2, 1.6), h), unitBox(8, 2));
    requireValidMesh(m);
    CHECK_THAT(fluidVolume(m), test::NearRel(1.0 - kPi * 0.04, 0.01));
    // Solid cells touch both z faces; the fluid on both sides of the cylinder is one region.
    CHECK(m.voids.empty());
    const VolumeMesh fluid = fluidRegion(m);
    CHECK(checkMesh(fluid).ok());
    CHECK(fluid.findPatch("wall") >= 0);
}

TEST_CASE("memory budget: a request beyond it is refused with the estimate", "[mesher][budget]") {
    MesherSettings s = unitBox(64, 10, 4);
    s.memoryBudgetBytes = 100e6;
    const LevelSet ls = sphere({0.5, 0.5, 0.5}, 0.3, 1.0 / 64);
    CHECK(estimateMeshMemory(ls, s) > 100e6);
    CHECK_THROWS_WITH(buildOctreeMesh(ls, s), Catch::Contains("MiB") && Catch::Contains("budget"));
    MesherSettings bad = unitBox(2, 1);
    bad.cells = {0, 2, 2};
    CHECK_THROWS_AS(buildOctreeMesh(ls, bad), ConfigError);
    bad = unitBox(2, 1);
    bad.domain.max.x = -1;
    CHECK_THROWS_AS(buildOctreeMesh(ls, bad), ConfigError);
}

TEST_CASE("memory estimate of a planar slab counts the surface inside the domain",
          "[mesher][budget]") {
    // A cylinder through a one-cell-thick slab and well beyond it (as the Schäfer–Turek case
    // has it): counted whole and as an octree, the estimate came out 56 times this mesh
    // (121 MB against 2.2 MB), and refused level 7 of that case.
    const Tool cyl = zCylinder({0.5, 0.25, 0.025}, 0.05, 0.15);
    MesherSettings s;
    s.domain = Aabb{{0, 0, 0}, {1, 0.5, 0.05}};
    s.cells = {20, 10, 1};
    s.levels = 4;
    s.buffer = 8;
    s.planarAxis = 2;
    const LevelSet ls = LevelSet::fromTool(cyl, 0.05 / 32);
    const double estimate = double(estimateMeshMemory(ls, s));
    const OctreeMesh m = buildOctreeMesh(ls, s);
    const double built =
        double(m.memoryEstimateBytes);  // the cells made, at the same bytes per cell
    INFO("estimate " << estimate << " bytes, built " << built << " bytes (" << m.mesh.cellCount
                     << " cells)");
    CHECK(estimate > 0.5 * built);
    CHECK(estimate < 4.0 * built);
}

namespace {
/// Progress that asks to stop once a stage of the given name starts, and counts the stages.
class CancelAtStage : public Progress {
public:
    explicit CancelAtStage(std::string stage) : stage_(std::move(stage)) {}
    void stage(const std::string& name) override {
        stages.push_back(name);
        if (name == stage_) hit_ = true;
    }
    bool cancelled() const override { return hit_; }
    std::vector<std::string> stages;

private:
    std::string stage_;
    std::atomic<bool> hit_{false};
};
}  // namespace

TEST_CASE("mesher: a cancel stops it in the stage it was asked in; the next run is whole",
          "[mesher][cancel]") {
    const LevelSet geometry = sphere({0.5, 0.5, 0.5}, 0.3, 0.01);
    const MesherSettings s = unitBox(8, 3, 2);
    // The stages that check: the refinement's levels and the face loops.
    for (const char* at : {"octree: refine", "mesh: faces"}) {
        CancelAtStage cancel(at);
        INFO("cancelled at " << at);
        CHECK_THROWS_AS(buildOctreeMesh(geometry, s, &cancel), CancelledError);
        REQUIRE_FALSE(cancel.stages.empty());
        CHECK(cancel.stages.back() == at);  // stopped there, no later stage began
    }
    CancelAtStage never("no such stage");
    const OctreeMesh m = buildOctreeMesh(geometry, s, &never);
    requireValidMesh(m);
    CHECK(never.stages.size() >= 8);
}
