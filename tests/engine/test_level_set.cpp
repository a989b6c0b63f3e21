// Level sets against analytic volumes: sphere, CSG lenses, tools, fillets, dirty surfaces,
// and real third-party geometry (OpenFOAM's tutorial surfaces).
#include "support/TestSupport.h"

#include "engine/core/Error.h"
#include "engine/geometry/LevelSet.h"
#include "engine/geometry/RayCaster.h"
#include "engine/geometry/Resolvability.h"
#include "engine/geometry/SurfaceChunks.h"
#include "engine/geometry/TriMesh.h"
#include "engine/io/SurfaceIO.h"

#include <cmath>
#include <map>

using namespace flowsculpt;

namespace {

constexpr double kPi = 3.14159265358979323846;

Tool sphereTool(Vec3 c, double r, ToolOperation op = ToolOperation::Add) {
    Tool t;
    t.shape = ToolShape::Sphere;
    t.center = c;
    t.radius = r;
    t.operation = op;
    return t;
}

/// Volume of the intersection of two spheres (radii r1, r2, centres d apart, overlapping).
double lensVolume(double r1, double r2, double d) {
    return kPi * std::pow(r1 + r2 - d, 2) *
           (d * d + 2 * d * r2 - 3 * r2 * r2 + 2 * d * r1 + 6 * r1 * r2 - 3 * r1 * r1) / (12 * d);
}
double sphereVolume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

TriMesh unitCube() {
    TriMesh m;
    for (int i = 0; i < 8; ++i)
        m.vertices.push_back({double(i & 1), double((i >> 1) & 1), double((i >> 2) & 1)});
    m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                   {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    return m;
}

TriMesh icosphere(int subdivisions, double radius, Vec3 centre = {}) {
    const double t = (1 + std::sqrt(5.0)) / 2;
    TriMesh m;
    m.vertices = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                  {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
    m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                   {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                   {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                   {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (int s = 0; s < subdivisions; ++s) {
        std::vector<std::array<std::uint32_t, 3>> next;
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
        auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
            auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            m.vertices.push_back((m.vertices[a] + m.vertices[b]) * 0.5);
            return mid[key] = std::uint32_t(m.vertices.size() - 1);
        };
        for (auto tri : m.triangles) {
            const std::uint32_t a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                                c = midpoint(tri[2], tri[0]);
            next.push_back({tri[0], a, c});
            next.push_back({tri[1], b, a});
            next.push_back({tri[2], c, b});
            next.push_back({a, b, c});
        }
        m.triangles = next;
    }
    for (Vec3& v : m.vertices) v = normalized(v) * radius + centre;
    return m;
}

}  // namespace

TEST_CASE("sphere level set: volume within 1% at 64 voxels per diameter", "[levelset]") {
    const double r = 0.5, h = 1.0 / 64;
    const LevelSet ls = LevelSet::fromTool(sphereTool({0.1, -0.2, 0.3}, r), h);
    CHECK_THAT(ls.volume(), test::NearRel(sphereVolume(r), 0.01));
    CHECK_THAT(ls.area(), test::NearRel(4 * kPi * r * r, 0.01));
    CHECK_THAT(ls.signedDistance({0.1, -0.2, 0.3}),
               test::Near(-ls.halfWidth(), 1e-6, 0));  // saturated inside
    CHECK_THAT(ls.signedDistance({0.1 + 0.5, -0.2, 0.3}), test::Near(0.0, 0.1 * h, 0));
    CHECK_THAT(ls.signedDistance({0.1 + 0.51, -0.2, 0.3}), test::Near(0.01, 0.1 * h, 0));
    const Vec3 g = ls.gradient({0.1, -0.2 + 0.5, 0.3});
    CHECK_THAT(g.y, test::Near(1.0, 0.02, 0));
    const Aabb b = ls.bounds();
    CHECK_THAT(b.min.x, test::Near(0.1 - r, 0.5 * h, 0));
    CHECK_THAT(b.max.z, test::Near(0.3 + r, 0.5 * h, 0));
    CHECK(ls.activeVoxelCount() > 0);
}

TEST_CASE("lattice samples and batch normals agree with sampling point by point", "[levelset]") {
    const double r = 0.3, h = 1.0 / 64;
    const LevelSet ls = LevelSet::fromTool(sphereTool({-0.05, 0.02, -0.11}, r), h);
    // Points about the surface on both sides of the origin (negative index coordinates too),
    // one deep inside and one far outside (saturated samples).
    std::vector<Vec3> points;
    for (int i = 0; i < 40; ++i) {
        const double t = 0.7 * i, s = 1.3 * i;
        const Vec3 dir{std::cos(t) * std::sin(s), std::sin(t) * std::sin(s), std::cos(s)};
        points.push_back(Vec3{-0.05, 0.02, -0.11} + dir * (r + h * (0.37 * (i % 5) - 0.8)));
    }
    points.push_back({-0.05, 0.02, -0.11});
    points.push_back({2.0, 2.0, 2.0});
    const std::vector<std::array<int, 3>> offsets{{0, 0, 0},  {1, 0, 0},  {-1, 0, 0}, {0, 2, 0},
                                                  {1, -1, 0}, {0, 1, -1}, {-2, 1, 1}};
    std::vector<float> lattice;
    ls.latticeSamples(points, offsets, lattice);
    REQUIRE(lattice.size() == points.size() * offsets.size());
    double worst = 0;
    for (std::size_t i = 0; i < points.size(); ++i)
        for (std::size_t j = 0; j < offsets.size(); ++j) {
            const Vec3 at =
                points[i] +
                Vec3{double(offsets[j][0]), double(offsets[j][1]), double(offsets[j][2])} * h;
            worst =
                std::max(worst, std::fabs(lattice[i * offsets.size() + j] - ls.signedDistance(at)));
        }
    CHECK(worst < 1e-5 * h);
    CHECK_THAT(lattice[(points.size() - 2) * offsets.size()], test::Near(-ls.halfWidth(), 1e-6, 0));
    CHECK_THAT(lattice[(points.size() - 1) * offsets.size()], test::Near(ls.halfWidth(), 1e-6, 0));
    std::vector<Vec3> normals;
    ls.normals(points, normals);
    REQUIRE(normals.size() == points.size());
    for (std::size_t i = 0; i + 2 < points.size(); ++i) {
        const Vec3 g = normalized(ls.gradient(points[i]));
        CHECK(length(normals[i] - g) < 1e-5);
        CHECK(dot(normals[i], normalized(points[i] - Vec3{-0.05, 0.02, -0.11})) > 0.99);
    }
    std::vector<float> none;
    LevelSet().latticeSamples(points, offsets, none);
    CHECK(none.size() == lattice.size());
}

TEST_CASE("lattice samples on a rotated grid step along the world's axes", "[levelset][io]") {
    // The grid's index axes are turned against the world's: the samples fall back to point
    // sampling at p + voxel * offset in world coordinates.
    const LevelSet ls = LevelSet::readVdb(std::string(FLOWSCULPT_SOURCE_DIR) +
                                          "/tests/data/levelset/rotated_sphere.vdb");
    const Vec3 centre{0.1, -0.2, 0.3};
    const double r = 0.5, h = ls.voxelSize();
    REQUIRE_THAT(h, test::Near(0.1, 1e-7, 0));  // written as a float
    std::vector<Vec3> points;
    for (int i = 0; i < 12; ++i) {
        const double t = 0.9 * i, s = 0.4 + 0.2 * i;
        points.push_back(centre +
                         Vec3{std::cos(t) * std::sin(s), std::sin(t) * std::sin(s), std::cos(s)} *
                             (r + 0.3 * h));
    }
    for (const Vec3& p : points)
        CHECK_THAT(ls.signedDistance(p),
                   test::Near(0.3 * h, 0.1 * h, 0));  // the file is the sphere
    const std::vector<std::array<int, 3>> offsets{
        {0, 0, 0}, {1, 0, 0}, {0, -1, 0}, {1, 1, 0}, {0, 0, 2}};
    std::vector<float> lattice;
    ls.latticeSamples(points, offsets, lattice);
    REQUIRE(lattice.size() == points.size() * offsets.size());
    for (std::size_t i = 0; i < points.size(); ++i)
        for (std::size_t j = 0; j < offsets.size(); ++j) {
            const Vec3 at =
                points[i] +
                Vec3{double(offsets[j][0]), double(offsets[j][1]), double(offsets[j][2])} * h;
            CHECK_THAT(lattice[i * offsets.size() + j],
                       test::Near(ls.signedDistance(at), 1e-6 * h, 0));
        }
    std::vector<Vec3> normals;
    ls.normals(points, normals);
    for (std::size_t i = 0; i < points.size(); ++i)
        CHECK(dot(normals[i], normalized(points[i] - centre)) > 0.99);
}

TEST_CASE("sphere from a triangle surface: winding-number sign, volume converges", "[levelset]") {
    const TriMesh sphere = icosphere(5, 0.5);
    double previousError = 1e9;
    for (double h : {1.0 / 16, 1.0 / 32, 1.0 / 64}) {
        const LevelSet ls = LevelSet::fromSurface(sphere, h);
        const double err = std::fabs(ls.volume() - std::fabs(sphere.signedVolume())) /
                           std::fabs(sphere.signedVolume());
        INFO("h = " << h << " rel. error " << err);
        CHECK(err < previousError);
        previousError = err;
    }
    CHECK(previousError < 0.005);
}

TEST_CASE("CSG of overlapping spheres matches the lens formulas", "[levelset][csg]") {
    const double r1 = 0.5, r2 = 0.4, d = 0.6, h = 1.0 / 80;
    const double lens = lensVolume(r1, r2, d);
    const Tool a = sphereTool({0, 0, 0}, r1);
    const Tool b = sphereTool({d, 0, 0}, r2);
    const LevelSet base = LevelSet::fromTool(a, h);
    const LevelSet other = LevelSet::fromTool(b, h);
    SECTION("union") {
        LevelSet ls = base;
        ls.combine(other, ToolOperation::Add);
        CHECK_THAT(ls.volume(), test::NearRel(sphereVolume(r1) + sphereVolume(r2) - lens, 0.01));
    }
    SECTION("difference") {
        LevelSet ls = base;
        ls.combine(other, ToolOperation::Remove);
        CHECK_THAT(ls.volume(), test::NearRel(sphereVolume(r1) - lens, 0.01));
    }
    SECTION("intersection") {
        LevelSet ls = base;
        ls.combine(other, ToolOperation::Intersect);
        CHECK_THAT(ls.volume(), test::NearRel(lens, 0.02));
    }
}

TEST_CASE("cylinder, box and capsule tools: volumes and placement", "[levelset][tools]") {
    const double h = 0.01;
    Tool cyl;
    cyl.shape = ToolShape::Cylinder;
    cyl.center = {0.1, 0.2, 0.3};
    cyl.radius = 0.2;
    cyl.length = 0.8;
    cyl.angles = {0, 0, 90};  // +y axis turned about z onto -x
    const LevelSet c = LevelSet::fromTool(cyl, h);
    CHECK_THAT(c.volume(), test::NearRel(kPi * 0.2 * 0.2 * 0.8, 0.01));
    CHECK(c.inside(cyl.center + Vec3{-0.38, 0, 0}));
    CHECK(c.inside(cyl.center + Vec3{0.38, 0, 0}));
    CHECK_FALSE(c.inside(cyl.center + Vec3{0, 0.3, 0}));

    Tool box;
    box.shape = ToolShape::Box;
    box.center = {0, 0, 0};
    box.radius = 0.25;  // half size in x and z
    box.length = 0.3;   // full size in y
    box.angles = {30, 20, 10};
    const LevelSet bx = LevelSet::fromTool(box, h);
    CHECK_THAT(bx.volume(), test::NearRel(0.5 * 0.3 * 0.5, 0.01));
    const Mat3 r = rotationXYZDegrees(box.angles);
    CHECK(bx.inside(r * Vec3{0.24, 0.14, -0.24}));
    CHECK_FALSE(bx.inside(r * Vec3{0.26, 0, 0}));

    Tool cap;
    cap.shape = ToolShape::Capsule;
    cap.radius = 0.15;
    cap.length = 0.5;
    cap.angles = {90, 0, 0};  // axis onto +z
    const LevelSet cp = LevelSet::fromTool(cap, h);
    CHECK_THAT(cp.volume(), test::NearRel(kPi * 0.15 * 0.15 * 0.5 + sphereVolume(0.15), 0.01));
    CHECK(cp.inside({0, 0, 0.39}));
    CHECK_FALSE(cp.inside({0, 0.39, 0}));
}

TEST_CASE("rotation convention: R = Rz * Ry * Rx about fixed axes", "[tools]") {
    const Mat3 rx = rotationXYZDegrees({90, 0, 0});
    const Vec3 y = rx * Vec3{0, 1, 0};
    CHECK_THAT(y.z, test::Near(1.0, 1e-12, 0));
    // x first, then z: y -> z (about x), z stays z (about z).
    const Vec3 yz = rotationXYZDegrees({90, 0, 90}) * Vec3{0, 1, 0};
    CHECK_THAT(yz.z, test::Near(1.0, 1e-12, 0));
    // z only: y -> -x.
    const Vec3 zx = rotationXYZDegrees({0, 0, 90}) * Vec3{0, 1, 0};
    CHECK_THAT(zx.x, test::Near(-1.0, 1e-12, 0));
    const Tool c = capsuleBetween({1, 2, 3}, {1.3, 2.4, 2.0}, 0.1, ToolOperation::Add);
    const Vec3 axis = rotationXYZDegrees(c.angles) * Vec3{0, 1, 0} * (0.5 * c.length);
    CHECK_THAT((c.center + axis).x, test::Near(1.3, 1e-12, 0));
    CHECK_THAT((c.center + axis).y, test::Near(2.4, 1e-12, 0));
    CHECK_THAT((c.center + axis).z, test::Near(2.0, 1e-12, 0));
}

TEST_CASE("blend radius makes a fillet", "[levelset][csg][blend]") {
    const double h = 1.0 / 100, r = 0.3, d = 0.5, k = 0.1;
    const LevelSet a = LevelSet::fromTool(sphereTool({0, 0, 0}, r), h);
    const LevelSet b = LevelSet::fromTool(sphereTool({d, 0, 0}, r), h);
    LevelSet sharp = a;
    sharp.combine(b, ToolOperation::Add);
    LevelSet smooth = a;
    smooth.combine(LevelSet::fromTool(sphereTool({d, 0, 0}, r), h, {}, k + 2 * h),
                   ToolOperation::Add, k);
    const double vSharp = sharp.volume(), vSmooth = smooth.volume();
    // The smooth union lies between the sharp union and the union grown by k/4 (the
    // polynomial blend digs at most k/4 below min(a, b)).
    const double grown = 2 * sphereVolume(r + k / 4) - lensVolume(r + k / 4, r + k / 4, d);
    INFO("sharp " << vSharp << " smooth " << vSmooth << " bound " << grown);
    CHECK(vSmooth > vSharp * 1.002);
    CHECK(vSmooth < grown);
    // Material fills the crease at the waist but not far from it.
    const double waist = std::sqrt(r * r - d * d / 4);
    const Vec3 crease{d / 2, waist + 0.01, 0};
    CHECK_FALSE(sharp.inside(crease));
    CHECK(smooth.inside(crease));
    CHECK_FALSE(smooth.inside({-r - 0.02, 0, 0}));
    // Fillets on removal: the difference keeps more than the sharp difference at the rim.
    LevelSet cut = a, cutSmooth = a;
    cut.combine(b, ToolOperation::Remove);
    cutSmooth.combine(LevelSet::fromTool(sphereTool({d, 0, 0}, r), h, {}, k + 2 * h),
                      ToolOperation::Remove, k);
    CHECK(cutSmooth.volume() < cut.volume());  // the rim is rounded off
}

TEST_CASE("offset and smoothing", "[levelset]") {
    const double h = 1.0 / 64;
    LevelSet ls = LevelSet::fromTool(sphereTool({0, 0, 0}, 0.4), h);
    ls.offset(0.05);
    CHECK_THAT(ls.volume(), test::NearRel(sphereVolume(0.45), 0.015));
    ls.offset(-0.1);
    CHECK_THAT(ls.volume(), test::NearRel(sphereVolume(0.35), 0.015));

    // Local smoothing rounds a box corner and leaves the far corner alone.
    Tool box;
    box.shape = ToolShape::Box;
    box.radius = 0.3;
    box.length = 0.6;
    LevelSet b = LevelSet::fromTool(box, h);
    const double before = b.volume();
    const Vec3 corner{0.3, 0.3, 0.3};
    const double farBefore = b.signedDistance({-0.29, -0.29, -0.29});
    b.smooth(10, corner, 0.15);
    CHECK(b.volume() < before);
    CHECK(b.signedDistance({0.29, 0.29, 0.29}) > 0);  // corner eaten
    CHECK_THAT(b.signedDistance({-0.29, -0.29, -0.29}), test::Near(farBefore, 1e-6, 0));
}

TEST_CASE("dirty cube (face missing, face duplicated, triangle flipped) keeps its volume",
          "[levelset][dirty]") {
    const TriMesh cube = unitCube();
    TriMesh dirty;
    dirty.vertices = cube.vertices;
    for (std::size_t t = 2; t < cube.triangles.size(); ++t)
        dirty.triangles.push_back(cube.triangles[t]);
    dirty.triangles.push_back(cube.triangles[2]);
    dirty.triangles.push_back(cube.triangles[3]);
    std::swap(dirty.triangles[4][1], dirty.triangles[4][2]);
    RepairReport report;
    const LevelSet ls = LevelSet::fromSurface(dirty, 1.0 / 64, {}, nullptr, &report);
    CHECK_THAT(ls.volume(), test::NearRel(1.0, 0.02));
    CHECK(report.holesFilled == 1);
    CHECK(report.duplicatesRemoved == 2);
    CHECK(report.trianglesFlipped == 1);
}

TEST_CASE("overlapping shells give their union; self-intersection is harmless",
          "[levelset][dirty]") {
    // Two interpenetrating closed spheres, one of them given inside-out.
    TriMesh a = icosphere(4, 0.5, {0, 0, 0});
    TriMesh b = icosphere(4, 0.4, {0.6, 0, 0});
    for (auto& t : b.triangles) std::swap(t[1], t[2]);
    TriMesh both = a;
    both.append(b);
    const LevelSet ls = LevelSet::fromSurface(both, 1.0 / 64);
    const double expected = sphereVolume(0.5) + sphereVolume(0.4) - lensVolume(0.5, 0.4, 0.6);
    CHECK_THAT(ls.volume(), test::NearRel(expected, 0.02));
    // A surface that encloses nothing is an error, not an empty solid.
    TriMesh sheet;
    sheet.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
    sheet.triangles = {{0, 1, 2}, {1, 3, 2}};
    CHECK_THROWS_WITH(LevelSet::fromSurface(sheet, 0.05), Catch::Contains("encloses nothing"));
}

TEST_CASE("VDB and extracted surface round trip", "[levelset][io]") {
    test::TempDir dir;
    const LevelSet ls = LevelSet::fromTool(sphereTool({0, 0, 0}, 0.5), 1.0 / 32);
    ls.writeVdb(dir.file("s.vdb"));
    const LevelSet back = LevelSet::readVdb(dir.file("s.vdb"));
    CHECK(back.activeVoxelCount() == ls.activeVoxelCount());
    CHECK(back.volume() == ls.volume());
    const TriMesh surface = ls.extractSurface();
    CHECK(surface.triangles.size() > 1000);
    CHECK_THAT(surface.signedVolume(), test::NearRel(ls.volume(), 0.01));  // outward orientation
    // Partial extraction gives the triangles of a region only.
    Aabb half;
    half.min = {0, -1, -1};
    half.max = {1, 1, 1};
    const TriMesh part = ls.extractSurface(half);
    CHECK(part.triangles.size() > surface.triangles.size() / 3);
    CHECK(part.triangles.size() < 2 * surface.triangles.size() / 3);
    test::writeText(dir.file("bad.vdb"), "not a vdb");
    CHECK_THROWS_AS(LevelSet::readVdb(dir.file("bad.vdb")), InputError);
    if (test::haveTool("vdb_print")) {
        std::string out;
        CHECK(test::run("vdb_print " + dir.file("s.vdb"), &out) == 0);
        CHECK(out.find("geometry") != std::string::npos);
    }
}

TEST_CASE("OpenFOAM tutorial surfaces load and give closed level sets", "[levelset][thirdparty]") {
    const std::string root = "/usr/share/doc/openfoam-examples/examples/";
    // The flange is closed; the wing is an open extrusion (both span ends missing) given
    // inside-out: the repair closes it and turns it outward.
    struct Case {
        const char* file;
        double voxelsAcross;
        std::size_t holes;
    };
    for (const Case& c : {Case{"resources/geometry/flange.stl.gz", 96, 0},
                          Case{"incompressible/pimpleFoam/RAS/wingMotion/wingMotion_snappyHexMesh/"
                               "constant/triSurface/wing_5degrees.obj.gz",
                               128, 2}}) {
        const std::string path = root + c.file;
        if (!test::haveFile(path)) continue;
        INFO(path);
        RepairReport report;
        const TriMesh surface = readSurface(path, &report);
        const double h = surface.bounds().largestExtent() / c.voxelsAcross;
        const LevelSet ls = LevelSet::fromSurface(surface, h, {}, nullptr, &report);
        CHECK(report.holesFilled == c.holes);
        // Closed: the extracted zero level set has no boundary edges, and the solid is not empty.
        const TriMesh iso = ls.extractSurface();
        CHECK(ls.volume() > 0);
        TriMesh check = iso;
        RepairReport isoReport;
        repairSurface(check, isoReport);
        CHECK(isoReport.holesFilled == 0);
        // The volume agrees with what the repaired (closed, outward) input encloses.
        TriMesh repaired = surface;
        RepairReport r;
        repairSurface(repaired, r);
        CHECK_THAT(ls.volume(), test::NearRel(repaired.signedVolume(), 0.02));
    }
}

TEST_CASE("surface chunks: a local edit re-extracts only nearby chunks, same as a rebuild",
          "[levelset][chunks]") {
    const double h = 1.0 / 64;
    LevelSet ls = LevelSet::fromTool(sphereTool({0, 0, 0}, 0.5), h);
    SurfaceChunks chunks(16);
    chunks.rebuild(ls);
    const std::size_t before = chunks.chunks().size();
    CHECK(before > 20);
    CHECK_THAT(chunks.merged().area(), test::NearRel(ls.extractSurface().area(), 1e-9));
    const Tool dab = sphereTool({0.5, 0, 0}, 0.08);
    ls.apply(dab);
    const std::vector<SurfaceChunks::Key> changed = chunks.update(ls, ls.influence(dab));
    CHECK(changed.size() < before / 4);
    // The patched chunk set equals a fresh extraction.
    SurfaceChunks fresh(16);
    fresh.rebuild(ls);
    CHECK(chunks.triangleCount() == fresh.triangleCount());
    CHECK_THAT(chunks.merged().area(), test::NearRel(fresh.merged().area(), 1e-9));
    CHECK_THAT(chunks.merged().signedVolume(), test::NearRel(fresh.merged().signedVolume(), 1e-9));

    // Picking through the dynamic Embree scene follows the chunks.
    DynamicRayCaster picker;
    for (const auto& [key, mesh] : chunks.chunks()) picker.set(key, mesh);
    picker.commit();
    const auto hit = picker.firstHit({2, 0, 0}, {-1, 0, 0});
    REQUIRE(hit.has_value());
    CHECK_THAT(hit->point.x, test::Near(0.58, 1.5 * h, 0));  // the dab's bump
    CHECK(hit->normal.x > 0.9);
    for (const auto& [key, mesh] : chunks.chunks()) picker.remove(key);
    picker.commit();
    CHECK_FALSE(picker.firstHit({2, 0, 0}, {-1, 0, 0}).has_value());
}

namespace {

/// An axis-aligned box whose six faces each have a vertex at their centre (a fan of four
/// triangles), so those vertices' normals are the faces' own.
TriMesh centredBox(const Vec3& lo, const Vec3& hi) {
    TriMesh m;
    for (int axis = 0; axis < 3; ++axis)
        for (int side = 0; side < 2; ++side) {
            const int u = (axis + 1) % 3, v = (axis + 2) % 3;
            const double at = side ? hi[axis] : lo[axis];
            auto point = [&](double a, double b) {
                Vec3 p;
                p[axis] = at;
                p[u] = a;
                p[v] = b;
                return p;
            };
            const std::uint32_t base = std::uint32_t(m.vertices.size());
            m.vertices.push_back(point(0.5 * (lo[u] + hi[u]), 0.5 * (lo[v] + hi[v])));
            m.vertices.push_back(point(lo[u], lo[v]));
            m.vertices.push_back(point(hi[u], lo[v]));
            m.vertices.push_back(point(hi[u], hi[v]));
            m.vertices.push_back(point(lo[u], hi[v]));
            for (std::uint32_t k = 0; k < 4; ++k) {
                std::array<std::uint32_t, 3> t{base, base + 1 + k, base + 1 + (k + 1) % 4};
                if (!side) std::swap(t[1], t[2]);  // outward: -axis on the low side
                m.triangles.push_back(t);
            }
        }
    return m;
}

}  // namespace

TEST_CASE("resolvability: thickness and gap along the vertex normals, in cells",
          "[geometry][resolvability]") {
    // Two plates 0.1 thick with a gap of 0.05 between them.
    TriMesh both = centredBox({0, 0, 0}, {1, 1, 0.1});
    const TriMesh upper = centredBox({0, 0, 0.15}, {1, 1, 0.25});
    const std::uint32_t offset = std::uint32_t(both.vertices.size());
    both.vertices.insert(both.vertices.end(), upper.vertices.begin(), upper.vertices.end());
    for (auto t : upper.triangles)
        both.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    REQUIRE(both.signedVolume() > 0);
    DynamicRayCaster caster;
    caster.set(0, both);
    caster.commit();
    const LocalSizes s = localSizes(both, caster, 0.5, 1e-6);
    // The centre vertices: faces z (axis 2) come last: low side then high side of each box.
    const std::size_t lowerBottom = 20, lowerTop = 25, upperBottom = offset + 20,
                      upperTop = offset + 25;
    CHECK_THAT(s.thickness[lowerTop], test::Near(0.1, 1e-6, 0));  // float values
    CHECK_THAT(s.gap[lowerTop], test::Near(0.05, 1e-6, 0));
    CHECK_THAT(s.gap[upperBottom], test::Near(0.05, 1e-6, 0));
    CHECK_THAT(s.thickness[upperTop], test::Near(0.1, 1e-6, 0));  // float values
    CHECK(s.gap[upperTop] == 0.5f);                               // nothing within reach above
    CHECK(s.gap[lowerBottom] == 0.5f);
    // In cells of 0.03: the gap is 1.7 cells across (lost), the top plate's far face 3.3.
    const std::vector<float> cells = cellsAcross(s, 0.03);
    CHECK_THAT(double(cells[lowerTop]), test::Near(0.05 / 0.03, 1e-5, 0));
    CHECK(cells[lowerTop] < 2);
    CHECK_THAT(double(cells[upperTop]), test::Near(0.1 / 0.03, 1e-5, 0));
}
