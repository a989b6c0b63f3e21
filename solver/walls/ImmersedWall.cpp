#include "solver/walls/ImmersedWall.h"

#include "engine/geometry/LevelSet.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>

namespace flowsculpt::solver {

namespace {

/// A cell's extents along x, y, z from its faces: the area on its +x side is e_y e_z, and so on.
Vec3 cellExtents(const FvMesh& m, std::size_t c) {
    double side[3] = {0, 0, 0};
    for (std::int64_t k = m.cellFaceStart[c]; k < m.cellFaceStart[c + 1]; ++k) {
        const std::int64_t ref = m.cellFaces[std::size_t(k)];
        Vec3 a;
        if (ref >= 0) {
            const auto& f = m.internal[std::size_t(ref)];
            a = f.owner == std::int32_t(c) ? f.area : -1.0 * f.area;
        } else {
            a = m.boundary[std::size_t(~ref)].area;
        }
        side[0] += std::max(a.x, 0.0);
        side[1] += std::max(a.y, 0.0);
        side[2] += std::max(a.z, 0.0);
    }
    auto e = [&](int i, int j, int k) {
        return side[i] > 0 ? std::sqrt(side[j] * side[k] / side[i]) : 0.0;
    };
    return {e(0, 1, 2), e(1, 0, 2), e(2, 0, 1)};
}

/// The axis along which v is largest (a face's normal axis).
int dominantAxis(const Vec3& v) {
    int a = 0;
    for (int i = 1; i < 3; ++i)
        if (std::fabs(v[i]) > std::fabs(v[a])) a = i;
    return a;
}

/// The translation that moves a face's neighbour next to its owner: zero except on cyclic faces.
Vec3 cyclicShift(const FvMesh& m, const FvMesh::InternalFace& f) {
    return f.delta - (m.centre[std::size_t(f.neighbour)] - m.centre[std::size_t(f.owner)]);
}

Vec3 unitAxis(int a) { return a == 0 ? Vec3{1, 0, 0} : (a == 1 ? Vec3{0, 1, 0} : Vec3{0, 0, 1}); }

/// The part of a triangle where a linear function with these vertex values is positive.
double positiveFraction(double a, double b, double c) {
    const int positive = (a > 0) + (b > 0) + (c > 0);
    if (positive == 3) return 1;
    if (positive == 0) return 0;
    // Put the lone vertex (the only positive one, or the only non-positive one) first.
    if ((positive == 1) == (b > 0))
        std::swap(a, b);
    else if ((positive == 1) == (c > 0))
        std::swap(a, c);
    const double lone = a * a / ((a - b) * (a - c));
    return positive == 1 ? lone : 1 - lone;
}

/// The first moment (area-weighted position, in units of the triangle's area) of the part of
/// triangle r[0..2] where a linear function with vertex values v is positive.
Vec3 positiveMoment(const Vec3* r, const double* v) {
    const int positive = (v[0] > 0) + (v[1] > 0) + (v[2] > 0);
    const Vec3 whole = (r[0] + r[1] + r[2]) / 3.0;
    if (positive == 3) return whole;
    if (positive == 0) return Vec3{0, 0, 0};
    // The lone vertex (the only positive one, or the only non-positive one) and its corner.
    int lone = 0;
    for (int i = 0; i < 3; ++i)
        if ((v[i] > 0) == (positive == 1)) lone = i;
    const int j = (lone + 1) % 3, k = (lone + 2) % 3;
    const double tj = v[lone] / (v[lone] - v[j]), tk = v[lone] / (v[lone] - v[k]);
    const double corner = tj * tk;  // its share of the area
    const Vec3 cornerCentre = r[lone] + (tj * (r[j] - r[lone]) + tk * (r[k] - r[lone])) / 3.0;
    return positive == 1 ? corner * cornerCentre : whole - corner * cornerCentre;
}

/// The part of a box where a linear function is positive: f = value at the centre, slope its
/// gradient, extents the box's edges. Closed form (inclusion-exclusion over the corners) in as
/// many dimensions as the function varies in: an axis it hardly changes along is dropped at
/// its mid value (the slab's third axis), where the 3D form would divide by almost zero.
double positiveBoxFraction(double value, const Vec3& slope, const Vec3& extents) {
    double n[3];
    double total = 0;
    for (int a = 0; a < 3; ++a) total += std::fabs(n[a] = slope[a] * extents[a]);
    // f = c + sum n_i x_i on the unit cube, all n_i >= 0 (flipping axes).
    double c = value - 0.5 * total;
    double kept[3];
    int d = 0;
    for (int a = 0; a < 3; ++a) {
        const double na = std::fabs(n[a]);
        if (na > 1e-4 * total)
            kept[d++] = na;
        else
            c += 0.5 * na;
    }
    // Fraction where sum kept_i x_i <= alpha is the solid; fluid is the rest.
    const double alpha = -c;
    if (d == 0) return value > 0 ? 1.0 : 0.0;
    if (alpha <= 0) return 1.0;
    double sumKept = 0;
    for (int i = 0; i < d; ++i) sumKept += kept[i];
    if (alpha >= sumKept) return 0.0;
    double sum = 0;
    for (int corner = 0; corner < (1 << d); ++corner) {
        double at = alpha;
        int sign = 1;
        for (int i = 0; i < d; ++i)
            if (corner & (1 << i)) at -= kept[i], sign = -sign;
        if (at > 0) sum += sign * (d == 1 ? at : (d == 2 ? at * at : at * at * at));
    }
    double denominator = 1;
    for (int i = 0; i < d; ++i) denominator *= kept[i] * (i + 1);
    return 1.0 - std::clamp(sum / denominator, 0.0, 1.0);
}

/// Signed distances to the solid made of the geometry and its periodic images (the smallest).
void solidDistances(const LevelSet& geometry, const std::vector<Vec3>& points,
                    const std::vector<Vec3>& periodicShifts, std::vector<float>& out) {
    geometry.signedDistances(points, out);
    const Aabb band = geometry.bandBounds();
    for (const Vec3& shift : periodicShifts) {
        std::vector<std::size_t> near;
        std::vector<Vec3> moved;
        for (std::size_t k = 0; k < points.size(); ++k)
            if (band.contains(points[k] + shift)) {
                near.push_back(k);
                moved.push_back(points[k] + shift);
            }
        if (near.empty()) continue;
        std::vector<float> e;
        geometry.signedDistances(moved, e);
        for (std::size_t j = 0; j < near.size(); ++j) out[near[j]] = std::min(out[near[j]], e[j]);
    }
}

/// The surface near an immersed face's cell: the nearest surface point and there the Hessian
/// of the distance (the shape operator; its trace, div n, is the curvature that bends the
/// wall profile), from second differences of the level set one voxel apart. Those are the
/// interpolated second differences of the nodal distances, so exact distances at the nodes
/// give them to O(voxel^2 / R^3); other steps would pick up the trilinear interpolation's own
/// error instead. Zero where a sample leaves the band.
struct SurfacePatch {
    Vec3 foot;
    std::array<double, 9> hessian{};
    double curvature() const { return hessian[0] + hessian[4] + hessian[8]; }
};

std::vector<SurfacePatch> surfacePatches(const LevelSet& geometry, const std::vector<Vec3>& centres,
                                         const std::vector<float>& phi,
                                         const std::vector<Vec3>& normals,
                                         const std::vector<char>& immersed) {
    const double v = geometry.voxelSize(), saturated = 0.999 * geometry.halfWidth();
    // The centre, +-v along each axis, and +-v along two axes at once (the mixed terms).
    std::vector<std::array<int, 3>> offsets{{0, 0, 0}};
    for (int a = 0; a < 3; ++a) {
        std::array<int, 3> o{0, 0, 0};
        o[std::size_t(a)] = 1;
        offsets.push_back(o);
        o[std::size_t(a)] = -1;
        offsets.push_back(o);
    }
    for (int a = 0; a < 3; ++a)
        for (int b = a + 1; b < 3; ++b)
            for (int sa : {1, -1})
                for (int sb : {1, -1}) {
                    std::array<int, 3> o{0, 0, 0};
                    o[std::size_t(a)] = sa;
                    o[std::size_t(b)] = sb;
                    offsets.push_back(o);
                }
    const std::size_t stencil = offsets.size();  // 19
    std::vector<SurfacePatch> out(centres.size());
    std::vector<Vec3> feet;
    std::vector<std::size_t> owner;
    for (std::size_t k = 0; k < centres.size(); ++k) {
        if (!immersed[k]) continue;
        out[k].foot = centres[k] - double(phi[k]) * normalized(normals[k]);
        feet.push_back(out[k].foot);
        owner.push_back(k);
    }
    std::vector<float> d;
    geometry.latticeSamples(feet, offsets, d);
    for (std::size_t j = 0; j < owner.size(); ++j) {
        const float* f = d.data() + stencil * j;
        if (std::any_of(f, f + stencil, [&](float x) { return !(std::fabs(x) < saturated); }))
            continue;
        std::array<double, 9>& H = out[owner[j]].hessian;
        for (int a = 0; a < 3; ++a)
            H[std::size_t(4 * a)] = (double(f[1 + 2 * a]) + f[2 + 2 * a] - 2.0 * f[0]) / (v * v);
        std::size_t m = 7;
        for (int a = 0; a < 3; ++a)
            for (int b = a + 1; b < 3; ++b, m += 4) {
                const double mixed = (double(f[m]) - f[m + 1] - f[m + 2] + f[m + 3]) / (4 * v * v);
                H[std::size_t(3 * a + b)] = H[std::size_t(3 * b + a)] = mixed;
            }
    }
    return out;
}

Vec3 times(const std::array<double, 9>& H, const Vec3& r) {
    return {H[0] * r.x + H[1] * r.y + H[2] * r.z, H[3] * r.x + H[4] * r.y + H[5] * r.z,
            H[6] * r.x + H[7] * r.y + H[8] * r.z};
}

/// An immersed wall face: its cell, its normal (into the solid), its area.
struct WallFace {
    std::int32_t cell;
    Vec3 normal;  // the face's, into the solid
    double area;
    Vec3 surfaceNormal;     // the surface's at the cell centre, into the fluid
    SurfacePatch surface;   // at the cell's nearest surface point (in the mesh's frame)
    Vec3 centre;            // the face's
    double cellDistance;    // the solid's signed distance at the cell centre
    std::int32_t boundary;  // index in mesh.boundary
};

/// The part of a box (centre, edges) that is fluid, by the wall cell's quadratic surface model
/// anchored at the distance phi at the box's centre: integrated on 2 x 2 x 2 sub-boxes.
double boxFluidFraction(const Vec3& centre, const Vec3& extents, double phi, const WallFace& wall) {
    const std::array<double, 9>& H = wall.surface.hessian;
    const Vec3 g = wall.surfaceNormal + times(H, centre - wall.surface.foot);
    // How far the model can move from its centre value inside the box.
    double reach = 0;
    for (int a = 0; a < 3; ++a) {
        reach += 0.5 * std::fabs(g[a]) * extents[a];
        for (int b = 0; b < 3; ++b)
            reach += 0.125 * std::fabs(H[std::size_t(3 * a + b)]) * extents[a] * extents[b];
    }
    if (std::fabs(phi) >= reach) return phi >= reach ? 1.0 : 0.0;
    double fraction = 0;
    for (int i = 0; i < 8; ++i) {
        const Vec3 r{extents.x * ((i & 1) ? 0.25 : -0.25), extents.y * ((i & 2) ? 0.25 : -0.25),
                     extents.z * ((i & 4) ? 0.25 : -0.25)};
        const Vec3 Hr = times(H, r);
        fraction +=
            positiveBoxFraction(phi + dot(g, r) + 0.5 * dot(r, Hr), g + Hr, extents * 0.5) / 8;
    }
    return fraction;
}

/// The part of a rectangle (centre, edge vectors db and dc) that is fluid, with the solid's
/// distance pc at its centre and across it the wall cell's surface model:
/// phi(x + r) = pc + g.r + r.H.r / 2, with g the normal carried over from the cell's surface
/// point. The square, split in two triangles, is cut exactly by the plane pc + g.r, and the
/// quadratic term moves the cut line by (r.H.r / 2) / |g| (Simpson along it). The plane
/// through the cell's own normal alone is h^2 / 8R off on a curved wall: a round pipe's section
/// came out 0.75 % too large at 3.3 cells per radius, 0.2 % with the correction.
double rectangleFluidFraction(const Vec3& centre, const Vec3& db, const Vec3& dc, double pc,
                              const WallFace& wall, Vec3* centroid = nullptr) {
    if (centroid) *centroid = centre;
    if (pc >= 0.5 * length(db + dc)) return 1;  // wholly fluid
    const std::array<double, 9>& H = wall.surface.hessian;
    const Vec3 g = wall.surfaceNormal + times(H, centre - wall.surface.foot);
    const double gb = dot(g, db), gc = dot(g, dc);
    const double c00 = pc - 0.5 * (gb + gc), c10 = c00 + gb, c01 = c00 + gc, c11 = c00 + gb + gc;
    double part = 0.5 * (positiveFraction(c00, c10, c11) + positiveFraction(c00, c11, c01));
    const Vec3 r00 = -0.5 * (db + dc), r10 = r00 + db, r01 = r00 + dc, r11 = r10 + dc;
    const Vec3 ta[3] = {r00, r10, r11}, tb[3] = {r00, r11, r01};
    const double va[3] = {c00, c10, c11}, vb[3] = {c00, c11, c01};
    // The centroid of the plane cut's fluid (the curvature's shift of the line left out).
    if (centroid && part > 0)
        *centroid = centre + (0.5 / part) * (positiveMoment(ta, va) + positiveMoment(tb, vb));
    const double lb = length(db), lc = length(dc);
    const double slope = std::hypot(gb / lb, gc / lc);
    if (!(slope > 0 && part > 0 && part < 1)) return part;
    auto bend = [&](const Vec3& r) { return 0.5 * dot(r, times(H, r)); };
    double shift = 0;
    auto crossing = [&](const Vec3* r, const double* v) {
        Vec3 ends[2];
        int found = 0;
        for (int i = 0; i < 3 && found < 2; ++i) {
            const int j = (i + 1) % 3;
            if ((v[i] > 0) != (v[j] > 0))
                ends[found++] = r[i] + (r[j] - r[i]) * (v[i] / (v[i] - v[j]));
        }
        if (found < 2) return;
        const double len = length(ends[1] - ends[0]);
        shift += len * (bend(ends[0]) + 4 * bend(0.5 * (ends[0] + ends[1])) + bend(ends[1])) / 6;
    };
    crossing(ta, va);
    crossing(tb, vb);
    return std::clamp(part + shift / (slope * lb * lc), 0.0, 1.0);
}

/// The removed box behind a castellated face of a cell with these extents: its centre (into
/// `centre`), the face's axis (into `axis`), its extents.
Vec3 boxBehind(const Vec3& faceCentre, const Vec3& normal, double area, Vec3 e, Vec3& centre,
               int& axis) {
    const int a = dominantAxis(normal);
    // A face smaller than the cell's side looks into a finer removed cell.
    if (area < 0.99 * e[(a + 1) % 3] * e[(a + 2) % 3]) e = e * 0.5;
    centre = faceCentre + unitAxis(a) * (0.5 * e[a] * (normal[a] > 0 ? 1.0 : -1.0));
    axis = a;
    return e;
}

/// The two edges of a box's side normal to axis a.
void sideEdges(const Vec3& e, int a, Vec3& db, Vec3& dc) {
    db = unitAxis((a + 1) % 3) * e[(a + 1) % 3];
    dc = unitAxis((a + 2) % 3) * e[(a + 2) % 3];
}

/// A coupling across a periodic pair (a cyclic face's halves are one internal face, shifted).
bool isCyclic(const FvMesh& mesh, const FvMesh::InternalFace& f) {
    return length(cyclicShift(mesh, f)) > 1e-9 * length(f.delta);
}

/// The removed cut cells behind the immersed wall faces, found once per box, and who claims
/// each: the wall cell whose face into it has the most fluid on its plane.
struct RemovedBoxes {
    struct Box {
        Vec3 centre, extents;
        std::vector<std::size_t> faces;  ///< wall faces that look into it
        std::int32_t claimant = -1;
        double fluid = 0;  ///< volume
    };
    std::vector<Box> boxes;
    std::vector<std::size_t> boxOfFace;  ///< per wall face
    std::vector<int> faceAxis;           ///< per wall face
    std::vector<Vec3> faceExtents;       ///< per wall face: the extents of the box behind it
    std::vector<double> aperture;        ///< per wall face: the fluid fraction on its plane
    std::vector<Vec3> apertureCentre;    ///< per wall face: that fluid's centroid
    /// Box centres on a lattice finer than any box: the same removed box from several faces has
    /// one key; a finer box's centre never falls on a coarser one's.
    double step = 1;
    using Key = std::array<std::int64_t, 3>;
    std::map<Key, std::size_t> boxAt;
    Key keyOf(const Vec3& x) const {
        return Key{std::llround(x.x / step), std::llround(x.y / step), std::llround(x.z / step)};
    }
    /// The box whose centre is x (boxes.size(): none).
    std::size_t find(const Vec3& x) const {
        const auto it = boxAt.find(keyOf(x));
        return it == boxAt.end() ? boxes.size() : it->second;
    }
};

/// The boxes behind the wall faces (none when there are no wall faces).
RemovedBoxes findRemovedBoxes(const std::vector<WallFace>& wallFaces,
                              const std::vector<Vec3>& extents) {
    RemovedBoxes r;
    r.boxOfFace.resize(wallFaces.size());
    r.faceAxis.resize(wallFaces.size());
    r.faceExtents.resize(wallFaces.size());
    std::vector<Vec3> boxCentre(wallFaces.size());
    double smallest = std::numeric_limits<double>::max();
    std::vector<int>& faceAxis = r.faceAxis;
    std::vector<Vec3>& faceExtents = r.faceExtents;
    for (std::size_t q = 0; q < wallFaces.size(); ++q) {
        const WallFace& w = wallFaces[q];
        const Vec3 e = boxBehind(w.centre, w.normal, w.area, extents[std::size_t(w.cell)],
                                 boxCentre[q], faceAxis[q]);
        faceExtents[q] = e;
        smallest = std::min({smallest, e.x, e.y, e.z});
    }
    if (wallFaces.empty()) return r;
    // Box centres on a lattice finer than any box: the same removed box from several faces has
    // one key; a finer box's centre never falls on a coarser one's.
    r.step = 0.1 * smallest;
    for (std::size_t q = 0; q < wallFaces.size(); ++q) {
        auto [it, added] = r.boxAt.emplace(r.keyOf(boxCentre[q]), r.boxes.size());
        if (added) r.boxes.push_back({boxCentre[q], faceExtents[q], {}, -1, 0});
        r.boxes[it->second].faces.push_back(q);
        r.boxOfFace[q] = it->second;
    }
    return r;
}

/// The apertures of the wall faces, and each box's claimant and fluid.
void claimBoxes(RemovedBoxes& r, const std::vector<WallFace>& wallFaces,
                const std::vector<std::int32_t>& surfaceOf, const LevelSet& geometry,
                const std::vector<Vec3>& periodicShifts) {
    std::vector<RemovedBoxes::Box>& boxes = r.boxes;
    const std::vector<Vec3>& faceExtents = r.faceExtents;
    const std::vector<int>& faceAxis = r.faceAxis;
    std::vector<Vec3> queryPoints;
    for (std::size_t q = 0; q < wallFaces.size(); ++q) queryPoints.push_back(wallFaces[q].centre);
    for (const RemovedBoxes::Box& b : boxes) queryPoints.push_back(b.centre);
    std::vector<float> queryPhi;
    solidDistances(geometry, queryPoints, periodicShifts, queryPhi);
    std::vector<double>& aperture = r.aperture;
    std::vector<Vec3>& apertureCentre = r.apertureCentre;
    aperture.resize(wallFaces.size());
    apertureCentre.resize(wallFaces.size());
    for (std::size_t q = 0; q < wallFaces.size(); ++q) {
        Vec3 db, dc;
        sideEdges(faceExtents[q], faceAxis[q], db, dc);
        aperture[q] = rectangleFluidFraction(wallFaces[q].centre, db, dc, queryPhi[q], wallFaces[q],
                                             &apertureCentre[q]);
    }
    for (std::size_t i = 0; i < boxes.size(); ++i) {
        RemovedBoxes::Box& box = boxes[i];
        std::size_t best = box.faces.front();
        for (std::size_t q : box.faces)
            if (aperture[q] > aperture[best] ||
                (aperture[q] == aperture[best] && wallFaces[q].cell < wallFaces[best].cell))
                best = q;
        if (!(aperture[best] > 0)) continue;
        const WallFace& model =
            wallFaces[std::size_t(surfaceOf[std::size_t(wallFaces[best].cell)])];
        const double fraction =
            boxFluidFraction(box.centre, box.extents, queryPhi[wallFaces.size() + i], model);
        if (!(fraction > 0)) continue;
        box.claimant = wallFaces[best].cell;
        box.fluid = fraction * box.extents.x * box.extents.y * box.extents.z;
    }
}

/// A face the merge adds between two cells.
struct NewFace {
    std::int32_t owner, neighbour;
    Vec3 area, centre;
};

/// A wall face into a box that another cell claims becomes a face between the two cells, with
/// the fluid area on its plane.
void facesIntoClaimedBoxes(const RemovedBoxes& r, const std::vector<WallFace>& wallFaces,
                           std::vector<NewFace>& added) {
    for (std::size_t q = 0; q < wallFaces.size(); ++q) {
        const RemovedBoxes::Box& box = r.boxes[r.boxOfFace[q]];
        const WallFace& w = wallFaces[q];
        if (box.claimant < 0 || box.claimant == w.cell || !(r.aperture[q] > 0)) continue;
        added.push_back(
            {w.cell, box.claimant, w.normal * (w.area * r.aperture[q]), r.apertureCentre[q]});
    }
}

/// The castellated faces that were not made immersed (their normal turns away from the
/// surface's) open the same way into a box that another cell claims; `removed` marks them.
void openCastellatedFaces(const FvMesh& mesh, int immersedPatch, const RemovedBoxes& r,
                          const std::vector<WallFace>& wallFaces,
                          const std::vector<std::int32_t>& surfaceOf,
                          const std::vector<Vec3>& extents, const LevelSet& geometry,
                          const std::vector<Vec3>& periodicShifts, std::vector<char>& removed,
                          std::vector<NewFace>& added) {
    const std::vector<RemovedBoxes::Box>& boxes = r.boxes;
    std::vector<std::int32_t> opened;
    std::vector<std::size_t> openedBox;
    std::vector<Vec3> openedCentres;
    for (std::int32_t b : mesh.patches[std::size_t(immersedPatch)].faces) {
        const auto& bf = mesh.boundary[std::size_t(b)];
        // Only a wall cell's: its wall face then closes it over the face's solid part.
        if (removed[std::size_t(b)] || surfaceOf[std::size_t(bf.owner)] < 0) continue;
        Vec3 centre;
        int axis;
        boxBehind(bf.centre, normalized(bf.area), length(bf.area), extents[std::size_t(bf.owner)],
                  centre, axis);
        const std::size_t box = r.find(centre);
        if (box == boxes.size() || boxes[box].claimant < 0 || boxes[box].claimant == bf.owner)
            continue;
        opened.push_back(b);
        openedBox.push_back(box);
        openedCentres.push_back(bf.centre);
    }
    std::vector<float> openedPhi;
    solidDistances(geometry, openedCentres, periodicShifts, openedPhi);
    for (std::size_t k = 0; k < opened.size(); ++k) {
        const auto& bf = mesh.boundary[std::size_t(opened[k])];
        const RemovedBoxes::Box& box = boxes[openedBox[k]];
        const WallFace& model = wallFaces[std::size_t(surfaceOf[std::size_t(box.claimant)])];
        Vec3 db, dc;
        sideEdges(box.extents, dominantAxis(bf.area), db, dc);
        Vec3 centroid;
        const double open =
            rectangleFluidFraction(bf.centre, db, dc, openedPhi[k], model, &centroid);
        if (!(open > 0)) continue;
        added.push_back({bf.owner, box.claimant, bf.area * open, centroid});
        removed[std::size_t(opened[k])] = 1;
    }
}

/// Two neighbouring boxes with different claimants get a face on their common plane (with its
/// fluid area); a box's side on the domain's boundary adds its fluid area to the claimant's
/// face of that patch on the same side.
void facesBetweenBoxes(FvMesh& mesh, int immersedPatch, const RemovedBoxes& r,
                       const std::vector<WallFace>& wallFaces,
                       const std::vector<std::int32_t>& surfaceOf, const LevelSet& geometry,
                       const std::vector<Vec3>& periodicShifts, std::vector<NewFace>& added) {
    const std::vector<RemovedBoxes::Box>& boxes = r.boxes;
    // Between boxes, and on the domain's boundary: the pieces, then one query for all.
    // The domain's box: its boundary faces' centres, and along a periodic axis the cyclic
    // faces' (the coupled halves are internal faces with a shift).
    const Aabb domain = [&] {
        Aabb d;
        for (const auto& b : mesh.boundary)
            if (b.patch != immersedPatch) d.expand(b.centre);
        for (const auto& f : mesh.internal)
            if (isCyclic(mesh, f)) d.expand(f.centre);
        return d;
    }();
    struct Piece {
        std::size_t box;
        int axis;
        double sign;
        std::int64_t other;  // neighbouring box, or -1: the domain's boundary
    };
    std::vector<Piece> pieces;
    std::vector<Vec3> pieceCentres;
    for (std::size_t i = 0; i < boxes.size(); ++i) {
        const RemovedBoxes::Box& box = boxes[i];
        if (box.claimant < 0) continue;
        for (int a = 0; a < 3; ++a)
            for (double sign : {1.0, -1.0}) {
                const Vec3 side = box.centre + unitAxis(a) * (0.5 * sign * box.extents[a]);
                const double tolerance = 0.01 * box.extents[a];
                if (side[a] > domain.max[a] - tolerance || side[a] < domain.min[a] + tolerance) {
                    pieces.push_back({i, a, sign, -1});
                    pieceCentres.push_back(side);
                    continue;
                }
                if (sign < 0) continue;  // each pair of boxes once
                const std::size_t next = r.find(box.centre + unitAxis(a) * box.extents[a]);
                if (next == boxes.size()) continue;
                const RemovedBoxes::Box& other = boxes[next];
                if (other.claimant < 0 || other.claimant == box.claimant ||
                    length(other.extents - box.extents) > 1e-3 * length(box.extents))
                    continue;
                pieces.push_back({i, a, sign, std::int64_t(next)});
                pieceCentres.push_back(side);
            }
    }
    std::vector<float> piecePhi;
    solidDistances(geometry, pieceCentres, periodicShifts, piecePhi);
    struct Addition {
        std::size_t face;
        Vec3 area, centre;
    };
    std::vector<Addition> boundaryAdditions;  // to the boundary faces
    for (std::size_t k = 0; k < pieces.size(); ++k) {
        const Piece& piece = pieces[k];
        const RemovedBoxes::Box& box = boxes[piece.box];
        const WallFace& model = wallFaces[std::size_t(surfaceOf[std::size_t(box.claimant)])];
        Vec3 db, dc;
        sideEdges(box.extents, piece.axis, db, dc);
        Vec3 centroid;
        const double open =
            rectangleFluidFraction(pieceCentres[k], db, dc, piecePhi[k], model, &centroid);
        if (!(open > 0)) continue;
        const Vec3 area = unitAxis(piece.axis) * (piece.sign * open * length(db) * length(dc));
        if (piece.other >= 0) {
            added.push_back(
                {box.claimant, boxes[std::size_t(piece.other)].claimant, area, centroid});
            continue;
        }
        // The claimant's own face of the domain on that side (the slab's symmetry planes, an
        // inlet the surface crosses); none there (a cyclic side): the fluid area is left out.
        const std::size_t C = std::size_t(box.claimant);
        for (std::int64_t j = mesh.cellFaceStart[C]; j < mesh.cellFaceStart[C + 1]; ++j) {
            const std::int64_t ref = mesh.cellFaces[std::size_t(j)];
            if (ref >= 0) continue;
            const auto& bf = mesh.boundary[std::size_t(~ref)];
            if (bf.patch == immersedPatch || dot(normalized(bf.area), normalized(area)) < 0.99)
                continue;
            boundaryAdditions.push_back({std::size_t(~ref), area, centroid});
            break;
        }
    }
    for (const Addition& add : boundaryAdditions) {
        auto& bf = mesh.boundary[add.face];
        const double grown = (length(bf.area) + length(add.area)) / length(bf.area);
        bf.centre = (length(bf.area) * bf.centre + length(add.area) * add.centre) /
                    (length(bf.area) + length(add.area));
        bf.area = bf.area * grown;
        bf.shearArea *= grown;
    }
}

/// The fluid of each wall cell: its own box's, and that of the boxes it claims.
void setFluidVolumes(FvMesh& mesh, const RemovedBoxes& r, const std::vector<WallFace>& wallFaces,
                     const std::vector<std::int32_t>& surfaceOf, const std::vector<Vec3>& extents) {
    if (mesh.fluidVolume.size() != std::size_t(mesh.cellCount)) mesh.fluidVolume = mesh.volume;
    for (std::size_t c = 0; c < surfaceOf.size(); ++c) {
        if (surfaceOf[c] < 0) continue;
        const WallFace& w = wallFaces[std::size_t(surfaceOf[c])];
        const Vec3& e = extents[c];
        mesh.fluidVolume[c] =
            boxFluidFraction(mesh.centre[c], e, w.cellDistance, w) * e.x * e.y * e.z;
    }
    for (const RemovedBoxes::Box& box : r.boxes)
        if (box.claimant >= 0) mesh.fluidVolume[std::size_t(box.claimant)] += box.fluid;
}

/// The new faces into the mesh: a new face between two cells that already share one on the
/// same side joins it (the fluid of two neighbouring boxes continues their cells' face).
void joinNewFaces(FvMesh& mesh, const std::vector<NewFace>& added) {
    auto sideOf = [](const Vec3& area) {
        const int a = dominantAxis(area);
        return 2 * a + (area[a] > 0 ? 1 : 0);
    };
    struct Joined {
        Vec3 area, moment;  // from the lower cell to the higher; moment: sum of |S| x centre
        std::int64_t existing = -1;
    };
    std::map<std::array<std::int64_t, 3>, Joined> joined;
    for (NewFace f : added) {
        if (f.owner > f.neighbour) {
            std::swap(f.owner, f.neighbour);
            f.area = -1.0 * f.area;
        }
        const std::array<std::int64_t, 3> key{f.owner, f.neighbour, sideOf(f.area)};
        auto it = joined.find(key);
        if (it == joined.end()) {
            Joined j{Vec3{0, 0, 0}, Vec3{0, 0, 0}, -1};
            const std::size_t P = std::size_t(f.owner);
            for (std::int64_t k = mesh.cellFaceStart[P]; k < mesh.cellFaceStart[P + 1]; ++k) {
                const std::int64_t ref = mesh.cellFaces[std::size_t(k)];
                if (ref < 0) continue;
                const auto& e = mesh.internal[std::size_t(ref)];
                const bool own = e.owner == f.owner;
                if ((own ? e.neighbour : e.owner) != f.neighbour || isCyclic(mesh, e))
                    continue;  // not across a period
                const Vec3 area = own ? e.area : -1.0 * e.area;
                if (sideOf(area) != key[2]) continue;
                j = {area, length(area) * e.centre, ref};
                break;
            }
            it = joined.emplace(key, j).first;
        }
        it->second.area += f.area;
        it->second.moment += length(f.area) * f.centre;
    }
    for (const auto& [key, j] : joined) {
        const Vec3 centre = j.moment / length(j.area);  // a sum of areas on one side: never zero
        if (j.existing >= 0) {
            auto& e = mesh.internal[std::size_t(j.existing)];
            const bool own = e.owner == std::int32_t(key[0]);
            e = makeInternalFace(mesh, e.owner, e.neighbour, own ? j.area : -1.0 * j.area, centre,
                                 cyclicShift(mesh, e));
        } else {
            mesh.internal.push_back(makeInternalFace(
                mesh, std::int32_t(key[0]), std::int32_t(key[1]), j.area, centre, Vec3{0, 0, 0}));
        }
    }
}

/// The wall: one face per wall cell, whose area vector closes it (minus the sum of all its
/// other faces), at the centroid of the cell's piece of the surface; the removed faces go, the
/// patches and the face lists are rebuilt.
void closeWallCells(FvMesh& mesh, const std::vector<WallFace>& wallFaces,
                    const std::vector<std::int32_t>& surfaceOf, const std::vector<Vec3>& extents,
                    const std::vector<char>& removed, double nearestWall) {
    std::vector<Vec3> closure(surfaceOf.size(), Vec3{0, 0, 0});
    for (const auto& f : mesh.internal) {
        if (surfaceOf[std::size_t(f.owner)] >= 0) closure[std::size_t(f.owner)] += f.area;
        if (surfaceOf[std::size_t(f.neighbour)] >= 0) closure[std::size_t(f.neighbour)] -= f.area;
    }
    for (std::size_t b = 0; b < mesh.boundary.size(); ++b)
        if (!removed[b] && surfaceOf[std::size_t(mesh.boundary[b].owner)] >= 0)
            closure[std::size_t(mesh.boundary[b].owner)] += mesh.boundary[b].area;
    // The wall piece's centroid from the closed cell's first moments: the faces of a cell of
    // fluid volume V satisfy the sum of (c_f - x_P) (S_f . m) = V m for any m, plane faces at
    // their centroids c_f exactly, so the wall's own term with m = S_w gives its centroid.
    // The shear acts there, not at the foot of the normal from the cell centre: for a corner
    // cut or a merged cell the two are up to a cell apart along the wall.
    std::vector<Vec3> wallMoment(surfaceOf.size(), Vec3{0, 0, 0});
    auto addMoment = [&](std::size_t c, const Vec3& centre, const Vec3& outward) {
        wallMoment[c] += dot(outward, closure[c]) * (centre - mesh.centre[c]);
    };
    for (const auto& f : mesh.internal) {
        const std::size_t o = std::size_t(f.owner), n = std::size_t(f.neighbour);
        if (surfaceOf[o] >= 0) addMoment(o, f.centre, f.area);
        // The neighbour sees the face through the cyclic translation (zero where none).
        if (surfaceOf[n] >= 0)
            addMoment(n, f.centre + (mesh.centre[n] - mesh.centre[o] - f.delta), -1.0 * f.area);
    }
    for (std::size_t b = 0; b < mesh.boundary.size(); ++b)
        if (!removed[b] && surfaceOf[std::size_t(mesh.boundary[b].owner)] >= 0)
            addMoment(std::size_t(mesh.boundary[b].owner), mesh.boundary[b].centre,
                      mesh.boundary[b].area);
    std::vector<FvMesh::BoundaryFace> boundary;
    boundary.reserve(mesh.boundary.size());
    for (std::size_t b = 0; b < mesh.boundary.size(); ++b)
        if (!removed[b]) boundary.push_back(mesh.boundary[b]);
    for (std::size_t c = 0; c < surfaceOf.size(); ++c) {
        if (surfaceOf[c] < 0) continue;
        const WallFace& w = wallFaces[std::size_t(surfaceOf[c])];
        const Vec3 n = w.surfaceNormal;
        const int a = dominantAxis(n);
        const double half = 0.5 * extents[c][a];
        FvMesh::BoundaryFace bf = mesh.boundary[std::size_t(w.boundary)];
        bf.area = -1.0 * closure[c];
        bf.wallNormal = n;
        bf.distance = std::clamp(w.cellDistance, nearestWall * half, 2.0 * half);
        // With m = S_w = -closure: (x_w - x_P) |S_w|^2 = V S_w + wallMoment. The offset along
        // the wall from the foot of the normal is kept (the height is the distance's); a
        // centroid more than a cell off (an inconsistent volume) falls back to the foot.
        const double areaSquared = dot(closure[c], closure[c]);
        const Vec3 foot = mesh.centre[c] - bf.distance * n;
        Vec3 along{0, 0, 0};
        if (areaSquared > 0) {
            const Vec3 centroid =
                mesh.centre[c] + (wallMoment[c] - mesh.fluidVolume[c] * closure[c]) / areaSquared;
            along = centroid - foot;
            along = along - dot(along, n) * n;
            if (!(length(along) <= std::max({extents[c].x, extents[c].y, extents[c].z})))
                along = Vec3{0, 0, 0};
        }
        // Onto the curved surface (its distance's Hessian at the foot): off the tangent plane
        // the wall value would sit in the fluid (a cylinder) or in the solid (a pipe).
        const double drop = 0.5 * dot(along, times(w.surface.hessian, along));
        bf.centre = bf.wallPoint = foot + along - drop * n;
        // The profile through the cell is curved by the wall's own curvature too: at a no-slip
        // wall nu u'' = dp/ds - nu kappa u' (kappa = div n, 1/R outside a cylinder), so the
        // slope from the centre's velocity is u_P / (d (1 - kappa d / 2)) less the pressure
        // term; both scale with the shear area. Without it the shear on a cylinder was
        // d / 2R low, a cell position's worth of noise.
        const double bend = std::clamp(0.5 * w.surface.curvature() * bf.distance, -0.5, 0.5);
        bf.shearArea = length(bf.area) / (1 - bend);
        boundary.push_back(bf);
    }
    mesh.boundary = std::move(boundary);
    for (auto& p : mesh.patches) p.faces.clear();
    for (std::size_t b = 0; b < mesh.boundary.size(); ++b)
        mesh.patches[std::size_t(mesh.boundary[b].patch)].faces.push_back(std::int32_t(b));
    connectFaces(mesh);
}

/// The removed cut cells' fluid joined to the wall cells as one control volume each, with its
/// own faces (Johansen & Colella 1998's cut cells, with the cells whose centre lies in the
/// solid merged into a neighbour). Behind each immersed wall face lies a removed box; a box with
/// fluid goes to the wall cell whose face into it has the most open area (its claimant). Then:
/// - a wall face into a box that another cell claims becomes an internal face between the two
///   cells, with the fluid area on its plane;
/// - two neighbouring boxes with different claimants get an internal face on their common
///   plane (with its fluid area), and a box's side on the domain's boundary adds its fluid area
///   to the claimant's face of that patch on the same side;
/// - the claimant's fluid volume takes the box's fluid;
/// - each wall cell's immersed faces become one wall face at the surface (at the centroid of
///   the cell's piece of it) whose area vector closes the cell: minus the sum of all its
///   other faces. So a uniform flow along the wall carries no net flux through a wall cell,
///   which the castellated faces with shared boxes did not give (their closure was 16-19 degrees
///   off the surface normal).
/// @param surfaceOf per cell: one of its wall faces (-1: not a wall cell)
void mergeRemovedBoxes(FvMesh& mesh, int immersedPatch, const std::vector<WallFace>& wallFaces,
                       const std::vector<std::int32_t>& surfaceOf, const std::vector<Vec3>& extents,
                       const LevelSet& geometry, const std::vector<Vec3>& periodicShifts,
                       double nearestWall) {
    if (wallFaces.empty()) return;
    RemovedBoxes boxes = findRemovedBoxes(wallFaces, extents);
    claimBoxes(boxes, wallFaces, surfaceOf, geometry, periodicShifts);
    std::vector<NewFace> added;
    facesIntoClaimedBoxes(boxes, wallFaces, added);
    std::vector<char> removed(mesh.boundary.size(), 0);
    for (const WallFace& w : wallFaces) removed[std::size_t(w.boundary)] = 1;
    openCastellatedFaces(mesh, immersedPatch, boxes, wallFaces, surfaceOf, extents, geometry,
                         periodicShifts, removed, added);
    facesBetweenBoxes(mesh, immersedPatch, boxes, wallFaces, surfaceOf, geometry, periodicShifts,
                      added);
    setFluidVolumes(mesh, boxes, wallFaces, surfaceOf, extents);
    joinNewFaces(mesh, added);
    closeWallCells(mesh, wallFaces, surfaceOf, extents, removed, nearestWall);
}

/// Cut-cell apertures for the faces of the immersed wall cells: each face's area (with its
/// diffusion coefficient and non-orthogonal part) becomes that of the fluid on its plane, and
/// its centre that fluid's centroid (where the flux through it is taken): the distance at the
/// face's centre and, across it, the wall cell's quadratic surface model (plane cut exactly on
/// two triangles, curvature by Simpson along the cut). Then the removed cut cells join the wall
/// cells (mergeRemovedBoxes), which also sets mesh.fluidVolume.
/// The wall force of a cell is what its momentum equation leaves to the walls; without the
/// apertures a prism's pressure gradient had no face to act through and went to the wall
/// (an immersed channel wall took 3-6 % of its shear as a spurious streamwise pressure force).
void applyFaceApertures(FvMesh& mesh, int immersedPatch, const std::vector<WallFace>& wallFaces,
                        const LevelSet& geometry, const std::vector<Vec3>& periodicShifts,
                        double nearestWall) {
    const std::size_t nc = std::size_t(mesh.cellCount);
    std::vector<std::int32_t> surfaceOf(
        nc, -1);  // a wall face of the cell (its surface patch); -1: not a wall cell
    auto isWallCell = [&](std::size_t c) { return surfaceOf[c] >= 0; };
    // Extents of the wall cells and their neighbours (the cells of the faces looked at), from
    // the faces before any aperture changes them.
    std::vector<Vec3> extents(nc, Vec3{0, 0, 0});
    std::vector<char> needExtents(nc, 0);
    for (const WallFace& w : wallFaces) {
        const std::size_t P = std::size_t(w.cell);
        needExtents[P] = 1;
        for (std::int64_t k = mesh.cellFaceStart[P]; k < mesh.cellFaceStart[P + 1]; ++k) {
            const std::int64_t ref = mesh.cellFaces[std::size_t(k)];
            if (ref >= 0) {
                needExtents[std::size_t(mesh.internal[std::size_t(ref)].owner)] = 1;
                needExtents[std::size_t(mesh.internal[std::size_t(ref)].neighbour)] = 1;
            }
        }
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nc, 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t c = r.begin(); c < r.end(); ++c)
            if (needExtents[c]) extents[c] = cellExtents(mesh, c);
    });
    for (const WallFace& w : wallFaces)
        surfaceOf[std::size_t(w.cell)] = std::int32_t(&w - wallFaces.data());
    struct Piece {
        std::int64_t face;    // an internal face, or ~index of a boundary face
        Vec3 centre, db, dc;  // the rectangle: centre and edge vectors, in the model cell's frame
        std::int32_t cell;    // the wall cell whose surface model applies
        Vec3
            frame;  // from the model cell's frame to the face's (a cyclic face seen from its neighbour)
    };
    std::vector<Piece> pieces;
    pieces.reserve(3 * wallFaces.size());
    auto addFace = [&](std::int64_t ref, const Vec3& area, const Vec3& centre, const Vec3& eo,
                       const Vec3& en, std::int32_t modelCell, const Vec3& frame) {
        const Vec3 nrm = normalized(area);
        const int a = dominantAxis(nrm);
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        // An octree face is the whole side of the smaller cell.
        const double lb = std::min(eo[b], en[b]), lc = std::min(eo[c], en[c]);
        pieces.push_back(
            {ref, centre - frame, unitAxis(b) * lb, unitAxis(c) * lc, modelCell, frame});
    };
    // The internal faces of the wall cells, each once (from its owner where both are wall cells).
    for (const WallFace& w : wallFaces) {
        const std::size_t cell = std::size_t(w.cell);
        if (surfaceOf[cell] != &w - wallFaces.data()) continue;  // the cell's other wall faces
        for (std::int64_t k = mesh.cellFaceStart[cell]; k < mesh.cellFaceStart[cell + 1]; ++k) {
            const std::int64_t f = mesh.cellFaces[std::size_t(k)];
            if (f < 0) continue;
            const auto& face = mesh.internal[std::size_t(f)];
            const std::size_t P = std::size_t(face.owner), N = std::size_t(face.neighbour);
            if (P != cell && isWallCell(P)) continue;
            // The face's centre is in the owner's frame; the neighbour sits across a period
            // by the cyclic shift.
            const Vec3 shift = isWallCell(P) ? Vec3{0, 0, 0} : cyclicShift(mesh, face);
            addFace(f, face.area, face.centre, extents[P], extents[N],
                    isWallCell(P) ? face.owner : face.neighbour, shift);
        }
    }
    // The domain's own faces at a wall cell (an inlet the surface crosses) too, so that what
    // enters a cell's fluid column is what its internal faces pass on.
    for (std::size_t k = 0; k < mesh.boundary.size(); ++k) {
        const auto& bf = mesh.boundary[k];
        const std::size_t P = std::size_t(bf.owner);
        if (bf.patch == immersedPatch || !isWallCell(P)) continue;
        addFace(~std::int64_t(k), bf.area, bf.centre, extents[P], extents[P], bf.owner,
                Vec3{0, 0, 0});
    }
    // The distance at each piece's centre, and across the piece the plane through it with the
    // wall cell's surface model (the plane exact for a flat wall, its curvature term for a
    // curved one): one level-set query per piece, not one per sample.
    std::vector<Vec3> centres(pieces.size());
    for (std::size_t q = 0; q < pieces.size(); ++q) centres[q] = pieces[q].centre;
    std::vector<float> centrePhi;
    solidDistances(geometry, centres, periodicShifts, centrePhi);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pieces.size(), 512),
                      [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t q = range.begin(); q < range.end(); ++q) {
            const Piece& piece = pieces[q];
            const WallFace& wall = wallFaces[std::size_t(surfaceOf[std::size_t(piece.cell)])];
            Vec3 centroid;
            const double fluid = rectangleFluidFraction(piece.centre, piece.db, piece.dc,
                                                        centrePhi[q], wall, &centroid);
            // A face the solid closes entirely keeps a sliver, so no cell is cut off from the rest.
            const double aperture = std::max(fluid, 0.02);
            if (aperture == 1) continue;
            if (piece.face >= 0) {
                auto& face = mesh.internal[std::size_t(piece.face)];
                face.centre = centroid + piece.frame;
                face.area = face.area * aperture;
                face.coefficient *= aperture;
                face.correction = face.correction * aperture;
            } else {
                auto& face = mesh.boundary[std::size_t(~piece.face)];
                face.centre = centroid + piece.frame;
                face.area = face.area * aperture;
                face.shearArea *= aperture;
            }
        }
    });
    mergeRemovedBoxes(mesh, immersedPatch, wallFaces, surfaceOf, extents, geometry, periodicShifts,
                      nearestWall);
}

/// The nearest surface point of every cell whose centre lies within the level set's band (less
/// a voxel, where the samples are true distances): x - phi n, through the periodic images (the
/// wall distance starts from these; FvMesh::nearSurface).
std::vector<FvMesh::SurfacePoint> nearSurfacePoints(const FvMesh& mesh, const LevelSet& geometry,
                                                    const std::vector<Vec3>& periodicShifts) {
    const Aabb band = geometry.bandBounds();
    const double reach = geometry.halfWidth() - geometry.voxelSize();
    std::vector<std::int32_t> cells;
    std::vector<Vec3> points;
    for (std::int32_t c = 0; c < mesh.cellCount; ++c) {
        const Vec3& x = mesh.centre[std::size_t(c)];
        bool inBand = band.contains(x);
        for (const Vec3& shift : periodicShifts) inBand = inBand || band.contains(x + shift);
        if (!inBand) continue;
        cells.push_back(c);
        points.push_back(x);
    }
    std::vector<float> phi;
    geometry.signedDistances(points, phi);
    std::vector<Vec3> where = points;
    for (const Vec3& shift : periodicShifts) {
        std::vector<Vec3> moved(points.size());
        for (std::size_t k = 0; k < points.size(); ++k) moved[k] = points[k] + shift;
        std::vector<float> e;
        geometry.signedDistances(moved, e);
        for (std::size_t k = 0; k < points.size(); ++k)
            if (e[k] < phi[k]) phi[k] = e[k], where[k] = moved[k];
    }
    std::vector<Vec3> normal;
    geometry.normals(where, normal);
    std::vector<FvMesh::SurfacePoint> out;
    for (std::size_t k = 0; k < points.size(); ++k)
        if (phi[k] >= 0 && phi[k] < reach && length(normal[k]) > 0)
            out.push_back({cells[k], points[k] - double(phi[k]) * normalized(normal[k])});
    return out;
}

}  // namespace

std::size_t applyImmersedWallDistances(FvMesh& mesh, const std::string& patch,
                                       const LevelSet& geometry,
                                       const std::vector<Vec3>& periodicShifts,
                                       double nearestWall) {
    const int p = mesh.findPatch(patch);
    if (p < 0) return 0;
    const auto& faces = mesh.patches[std::size_t(p)].faces;
    std::vector<Vec3> centres(faces.size());
    for (std::size_t k = 0; k < faces.size(); ++k)
        centres[k] = mesh.centre[std::size_t(mesh.boundary[std::size_t(faces[k])].owner)];
    // The solid is the union of the geometry and its periodic images: the distance is the
    // smallest over them, the normal that of the nearest.
    std::vector<float> phi;
    geometry.signedDistances(centres, phi);
    std::vector<Vec3> nearest(faces.size(), Vec3{0, 0, 0});
    // An image can only be nearer where the shifted point falls in the level set's band box:
    // outside it the sample reads +halfWidth, which no sample exceeds. Only those few points
    // (near the periodic boundaries) are queried again.
    const Aabb band = geometry.bandBounds();
    for (const Vec3& shift : periodicShifts) {
        std::vector<std::size_t> near;
        std::vector<Vec3> moved;
        for (std::size_t k = 0; k < faces.size(); ++k)
            if (band.contains(centres[k] + shift)) {
                near.push_back(k);
                moved.push_back(centres[k] + shift);
            }
        if (near.empty()) continue;
        std::vector<float> e;
        geometry.signedDistances(moved, e);
        for (std::size_t j = 0; j < near.size(); ++j)
            if (e[j] < phi[near[j]]) {
                phi[near[j]] = e[j];
                nearest[near[j]] = shift;
            }
    }
    std::vector<Vec3> where = centres;
    for (std::size_t k = 0; k < faces.size(); ++k) where[k] += nearest[k];
    std::vector<Vec3> grad;
    geometry.normals(where, grad);
    const double saturated = 0.999 * geometry.halfWidth();
    // Which faces take the immersed wall: a fluid centre whose surface normal faces the face.
    // A centre at the band's edge reads the saturated +halfWidth, not its distance: such a
    // face keeps the castellated wall (a level set finer than the mesh needs a wider band).
    std::vector<char> immersed(faces.size(), 0);
    for (std::size_t k = 0; k < faces.size(); ++k) {
        const Vec3 n = normalized(
            mesh.boundary[std::size_t(faces[k])].area);  // from the fluid cell into the solid
        immersed[k] = phi[k] >= 0 && phi[k] < saturated && length(grad[k]) > 0 &&
                      -dot(normalized(grad[k]), n) > 0;
    }
    // One surface patch per cell (its faces share the centre, so the nearest point too).
    std::vector<std::int64_t> representative(std::size_t(mesh.cellCount), -1);
    std::vector<char> firstOfCell(faces.size(), 0);
    for (std::size_t k = 0; k < faces.size(); ++k) {
        if (!immersed[k]) continue;
        std::int64_t& r = representative[std::size_t(mesh.boundary[std::size_t(faces[k])].owner)];
        if (r < 0) r = std::int64_t(k), firstOfCell[k] = 1;
    }
    std::vector<SurfacePatch> surfaces = surfacePatches(geometry, where, phi, grad, firstOfCell);
    for (std::size_t k = 0; k < faces.size(); ++k)
        if (immersed[k] && !firstOfCell[k])
            surfaces[k] = surfaces[std::size_t(
                representative[std::size_t(mesh.boundary[std::size_t(faces[k])].owner)])];
    std::vector<WallFace> wallFaces;
    for (std::size_t k = 0; k < faces.size(); ++k) {
        if (!immersed[k]) continue;
        const FvMesh::BoundaryFace& b = mesh.boundary[std::size_t(faces[k])];
        SurfacePatch surface = surfaces[k];
        surface.foot -= nearest[k];  // back to the cell's own frame
        wallFaces.push_back({b.owner, normalized(b.area), length(b.area), normalized(grad[k]),
                             surface, b.centre, double(phi[k]), faces[k]});
    }
    applyFaceApertures(mesh, p, wallFaces, geometry, periodicShifts, nearestWall);
    mesh.nearSurface = nearSurfacePoints(mesh, geometry, periodicShifts);
    return wallFaces.size();
}

}  // namespace flowsculpt::solver
