#include "solver/ImmersedWall.h"

#include "engine/LevelSet.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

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
    auto e = [&](int i, int j, int k) { return side[i] > 0 ? std::sqrt(side[j] * side[k] / side[i]) : 0.0; };
    return {e(0, 1, 2), e(1, 0, 2), e(2, 0, 1)};
}

Vec3 unitAxis(int a) { return a == 0 ? Vec3{1, 0, 0} : (a == 1 ? Vec3{0, 1, 0} : Vec3{0, 0, 1}); }

/// Counts how many claims fall on the same lattice key: add() each claim, then counts() gives
/// each claim the number of claims on its key (a sort, not a tree: tens of thousands of
/// claims per remesh).
class ClaimCounter {
public:
    using Key = std::array<std::int64_t, 3>;
    /// A claim on the lattice point nearest `at` (lattice spacing `step`).
    std::int64_t add(const Vec3& at, double step) {
        keys_.push_back({std::llround(at.x / step), std::llround(at.y / step), std::llround(at.z / step)});
        return std::int64_t(keys_.size()) - 1;
    }
    std::vector<int> counts() const {
        std::vector<std::size_t> order(keys_.size());
        for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
        std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return keys_[a] < keys_[b]; });
        std::vector<int> out(keys_.size(), 0);
        for (std::size_t i = 0; i < order.size();) {
            std::size_t j = i;
            while (j < order.size() && keys_[order[j]] == keys_[order[i]]) ++j;
            for (std::size_t k = i; k < j; ++k) out[order[k]] = int(j - i);
            i = j;
        }
        return out;
    }

private:
    std::vector<Key> keys_;
};

/// The part of a triangle where a linear function with these vertex values is positive.
double positiveFraction(double a, double b, double c) {
    const int positive = (a > 0) + (b > 0) + (c > 0);
    if (positive == 3) return 1;
    if (positive == 0) return 0;
    // Put the lone vertex (the only positive one, or the only non-positive one) first.
    if ((positive == 1) == (b > 0)) std::swap(a, b);
    else if ((positive == 1) == (c > 0)) std::swap(a, c);
    const double lone = a * a / ((a - b) * (a - c));
    return positive == 1 ? lone : 1 - lone;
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
        if (na > 1e-4 * total) kept[d++] = na;
        else c += 0.5 * na;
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
void solidDistances(const LevelSet& geometry, const std::vector<Vec3>& points, const std::vector<Vec3>& periodicShifts,
                    std::vector<float>& out) {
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

std::vector<SurfacePatch> surfacePatches(const LevelSet& geometry, const std::vector<Vec3>& centres, const std::vector<float>& phi,
                                         const std::vector<Vec3>& normals, const std::vector<char>& immersed) {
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
        if (std::any_of(f, f + stencil, [&](float x) { return !(std::fabs(x) < saturated); })) continue;
        std::array<double, 9>& H = out[owner[j]].hessian;
        for (int a = 0; a < 3; ++a) H[std::size_t(4 * a)] = (double(f[1 + 2 * a]) + f[2 + 2 * a] - 2.0 * f[0]) / (v * v);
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
    return {H[0] * r.x + H[1] * r.y + H[2] * r.z, H[3] * r.x + H[4] * r.y + H[5] * r.z, H[6] * r.x + H[7] * r.y + H[8] * r.z};
}

/// An immersed wall face: its cell, its normal (into the solid), its area.
struct WallFace {
    std::int32_t cell;
    Vec3 normal;         // the face's, into the solid
    double area;
    Vec3 surfaceNormal;  // the surface's at the cell centre, into the fluid
    SurfacePatch surface;  // at the cell's nearest surface point (in the mesh's frame)
    Vec3 centre;           // the face's
    double cellDistance;   // the solid's signed distance at the cell centre
};

/// The fluid volume of each immersed wall cell: the fluid in its own box, plus its share of
/// the fluid in the removed boxes behind its wall faces (shared between the wall cells that
/// reach the same one, as the apertures' strips are). Each box is integrated on 2 x 2 x 2
/// sub-boxes with the cell's quadratic surface model, anchored by the distance at the box's
/// centre. Castellated cell plus prisms along the face normals, the estimate before, counted
/// a staircase's inner corners twice: a round pipe's fluid came out 3.8 % too large at 3.3
/// cells per radius, and its pressure gradient as much too small.
/// @param surfaceOf per cell: one of its wall faces (-1: not a wall cell)
void fluidVolumes(FvMesh& mesh, const std::vector<WallFace>& wallFaces, const std::vector<std::int32_t>& surfaceOf,
                  const std::vector<Vec3>& extents, const LevelSet& geometry, const std::vector<Vec3>& periodicShifts) {
    struct Box {
        std::int32_t cell;
        Vec3 centre, extents;
        std::int64_t claim;  // -1: the cell's own box, else its claim in claimCounter
    };
    std::vector<Box> boxes;
    for (std::size_t c = 0; c < surfaceOf.size(); ++c)
        if (surfaceOf[c] >= 0) boxes.push_back({std::int32_t(c), mesh.centre[c], extents[c], -1});
    ClaimCounter claimCounter;
    for (const WallFace& w : wallFaces) {
        const std::size_t P = std::size_t(w.cell);
        Vec3 e = extents[P];
        int a = 0;
        for (int i = 1; i < 3; ++i)
            if (std::fabs(w.normal[i]) > std::fabs(w.normal[a])) a = i;
        // A face smaller than the cell's side looks into a finer removed cell.
        if (w.area < 0.99 * e[(a + 1) % 3] * e[(a + 2) % 3]) e = e * 0.5;
        const Vec3 centre = w.centre + unitAxis(a) * (0.5 * e[a] * (w.normal[a] > 0 ? 1.0 : -1.0));
        const double lattice = 0.1 * std::min({e.x, e.y, e.z});
        boxes.push_back({w.cell, centre, e, claimCounter.add(centre, lattice)});
    }
    const std::vector<int> claims = claimCounter.counts();
    // The own boxes' centre distances are known; only the removed boxes are looked up.
    const std::size_t ownBoxes = boxes.size() - wallFaces.size();
    std::vector<Vec3> centres(wallFaces.size());
    for (std::size_t q = ownBoxes; q < boxes.size(); ++q) centres[q - ownBoxes] = boxes[q].centre;
    std::vector<float> removedPhi;
    solidDistances(geometry, centres, periodicShifts, removedPhi);
    std::vector<double> phi(boxes.size());
    for (std::size_t q = 0; q < boxes.size(); ++q)
        phi[q] = q < ownBoxes ? wallFaces[std::size_t(surfaceOf[std::size_t(boxes[q].cell)])].cellDistance : removedPhi[q - ownBoxes];
    if (mesh.fluidVolume.size() != std::size_t(mesh.cellCount)) mesh.fluidVolume = mesh.volume;
    std::vector<double> volume(surfaceOf.size(), 0.0);
    std::vector<double> share(boxes.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, boxes.size(), 1024), [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t q = range.begin(); q < range.end(); ++q) {
            const Box& box = boxes[q];
            const std::size_t P = std::size_t(box.cell);
            const WallFace& wall = wallFaces[std::size_t(surfaceOf[P])];
            const std::array<double, 9>& H = wall.surface.hessian;
            const Vec3 g = wall.surfaceNormal + times(H, box.centre - wall.surface.foot);
            // How far the model can move from its centre value inside the box.
            double reach = 0;
            for (int a = 0; a < 3; ++a) {
                reach += 0.5 * std::fabs(g[a]) * box.extents[a];
                for (int b = 0; b < 3; ++b) reach += 0.125 * std::fabs(H[std::size_t(3 * a + b)]) * box.extents[a] * box.extents[b];
            }
            double fraction = phi[q] >= reach ? 1.0 : 0.0;
            if (std::fabs(phi[q]) < reach) {
                fraction = 0;
                for (int i = 0; i < 8; ++i) {
                    const Vec3 r{box.extents.x * ((i & 1) ? 0.25 : -0.25), box.extents.y * ((i & 2) ? 0.25 : -0.25),
                                 box.extents.z * ((i & 4) ? 0.25 : -0.25)};
                    const Vec3 Hr = times(H, r);
                    fraction += positiveBoxFraction(phi[q] + dot(g, r) + 0.5 * dot(r, Hr), g + Hr, box.extents * 0.5) / 8;
                }
            }
            share[q] = fraction * box.extents.x * box.extents.y * box.extents.z / (box.claim < 0 ? 1 : claims[std::size_t(box.claim)]);
        }
    });
    for (std::size_t q = 0; q < boxes.size(); ++q) volume[std::size_t(boxes[q].cell)] += share[q];
    for (std::size_t c = 0; c < surfaceOf.size(); ++c)
        if (surfaceOf[c] >= 0) mesh.fluidVolume[c] = volume[c];
}

/// Cut-cell apertures for the faces of the immersed wall cells: each face's area (with its
/// diffusion coefficient and non-orthogonal part) becomes that of the fluid on its plane, so
/// that the faces bound the cell's fluid (its own box's and its share of the removed boxes
/// behind its wall faces; fluidVolumes, called at the end). Two parts:
/// - the surface crossing the face blocks part of it (the solid that reaches into the cells
///   from behind their wall faces): the distance at the piece's centre and, across it, the
///   wall cell's quadratic surface model (plane cut exactly on two triangles, curvature by
///   Simpson along the cut);
/// - where both cells have a full wall face on the same side, their fluid meets on the face's
///   plane one cell further on, inside the removed cells: the face's flow area extends there
///   (shared when more faces reach the same removed face).
/// Also sets mesh.fluidVolume for the wall cells.
/// The wall force of a cell is what its momentum equation leaves to the walls; without the
/// apertures a prism's pressure gradient had no face to act through and went to the wall
/// (an immersed channel wall took 3-6 % of its shear as a spurious streamwise pressure force).
void applyFaceApertures(FvMesh& mesh, int immersedPatch, const std::vector<WallFace>& wallFaces, const LevelSet& geometry,
                        const std::vector<Vec3>& periodicShifts) {
    const std::size_t nc = std::size_t(mesh.cellCount);
    std::vector<unsigned char> wallSides(nc, 0);  // bit 2a: a full wall face on the +a side, 2a + 1: on the -a side
    std::vector<std::int32_t> surfaceOf(nc, -1);  // a wall face of the cell (its surface patch); -1: not a wall cell
    auto isWallCell = [&](std::size_t c) { return surfaceOf[c] >= 0; };
    // Extents of the wall cells and their neighbours (the cells of the faces looked at).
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
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nc, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t c = r.begin(); c < r.end(); ++c)
            if (needExtents[c]) extents[c] = cellExtents(mesh, c);
    });
    for (const WallFace& w : wallFaces) {
        const std::size_t P = std::size_t(w.cell);
        surfaceOf[P] = std::int32_t(&w - wallFaces.data());
        const Vec3& e = extents[P];
        for (int a = 0; a < 3; ++a)
            if (std::fabs(w.normal[a]) > 0.99 && w.area > 0.99 * e[(a + 1) % 3] * e[(a + 2) % 3])
                wallSides[P] |= static_cast<unsigned char>(1u << (2 * a + (w.normal[a] > 0 ? 0 : 1)));
    }
    // Each face's plane as pieces: the face itself, and a strip of the same size
    // beyond each edge where the extension applies (the corners between two strips are left
    // out: no prism reaches them along a face normal).
    struct Piece {
        std::int64_t face;   // an internal face, or ~index of a boundary face
        Vec3 centre, db, dc; // the rectangle: centre and edge vectors
        std::int64_t strip;  // -1 for the face itself, else its claim in stripCounter
        std::int32_t cell;   // the wall cell whose surface model applies
    };
    std::vector<Piece> pieces;
    pieces.reserve(4 * wallFaces.size());  // about 3.3 per wall face on the demo
    // Strips keyed by their centre on a lattice of a tenth of the face: a removed cell's face
    // that several wall cells reach is shared between them, not counted twice.
    ClaimCounter stripCounter;
    std::int32_t modelCell = 0;  // of the face being added
    auto addPiece = [&](std::int64_t ref, const Vec3& centre, const Vec3& db, const Vec3& dc, std::int64_t strip) {
        pieces.push_back({ref, centre, db, dc, strip, modelCell});
    };
    auto addFace = [&](std::int64_t ref, const Vec3& area, const Vec3& centre, const Vec3& eo, const Vec3& en, unsigned sides) {
        const Vec3 nrm = normalized(area);
        int a = 0;
        for (int i = 1; i < 3; ++i)
            if (std::fabs(nrm[i]) > std::fabs(nrm[a])) a = i;
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        // An octree face is the whole side of the smaller cell.
        const double lb = std::min(eo[b], en[b]), lc = std::min(eo[c], en[c]);
        const Vec3 db = unitAxis(b) * lb, dc = unitAxis(c) * lc;
        addPiece(ref, centre, db, dc, -1);
        if (!(std::fabs(eo[b] - en[b]) < 1e-3 * lb && std::fabs(eo[c] - en[c]) < 1e-3 * lc)) return;
        const double lattice = 0.1 * std::min(lb, lc);
        for (int bit = 0; bit < 6; ++bit) {
            const int axis = bit / 2;
            if (axis == a || !(sides & (1u << bit))) continue;
            const Vec3 at = centre + (axis == b ? db : dc) * (bit % 2 == 0 ? 1.0 : -1.0);
            addPiece(ref, at, db, dc, stripCounter.add(at, lattice));
        }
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
            modelCell = isWallCell(P) ? face.owner : face.neighbour;
            addFace(f, face.area, face.centre, extents[P], extents[N], wallSides[P] & wallSides[N]);
        }
    }
    // The domain's own faces at a wall cell (an inlet the surface crosses) too, so that what
    // enters a cell's fluid column is what its internal faces pass on.
    for (std::size_t k = 0; k < mesh.boundary.size(); ++k) {
        const auto& bf = mesh.boundary[k];
        const std::size_t P = std::size_t(bf.owner);
        if (bf.patch == immersedPatch || !isWallCell(P)) continue;
        const Vec3& e = extents[P];
        modelCell = bf.owner;
        addFace(~std::int64_t(k), bf.area, bf.centre, e, e, wallSides[P]);
    }
    // The distance at each piece's centre, and across the piece the plane through it with the
    // wall cell's surface normal (exact for a flat wall; h^2 / 8R off across a piece on a
    // curved one): one level-set query per piece, not one per sample.
    const std::vector<int> stripClaims = stripCounter.counts();
    std::vector<Vec3> centres(pieces.size());
    for (std::size_t q = 0; q < pieces.size(); ++q) centres[q] = pieces[q].centre;
    std::vector<float> centrePhi;
    solidDistances(geometry, centres, periodicShifts, centrePhi);
    // Sum the pieces of each face (they are consecutive), then scale the face.
    std::vector<std::size_t> faceStart;
    for (std::size_t q = 0; q < pieces.size(); ++q)
        if (q == 0 || pieces[q].face != pieces[q - 1].face) faceStart.push_back(q);
    faceStart.push_back(pieces.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faceStart.size() - 1, 512), [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t faceIndex = range.begin(); faceIndex < range.end(); ++faceIndex) {
        std::size_t q = faceStart[faceIndex];
        const std::int64_t ref = pieces[q].face;
        double fluid = 0;
        for (; q < faceStart[faceIndex + 1]; ++q) {
            const Piece& piece = pieces[q];
            const double pc = centrePhi[q];
            double part = 1;
            if (pc < 0.5 * length(piece.db + piece.dc)) {  // else wholly fluid
                // The distance about the piece's centre as the wall cell's surface has it:
                // phi(x + r) = pc + g.r + r.H.r / 2, with g the normal carried over from the
                // cell's surface point. The square, split in two triangles, is cut exactly by
                // the plane pc + g.r, and the quadratic term moves the cut line by
                // (r.H.r / 2) / |g| (Simpson along it). The plane through the cell's own normal
                // alone is h^2 / 8R off on a curved wall: a round pipe's section came out
                // 0.75 % too large at 3.3 cells per radius, 0.2 % with the correction.
                const std::size_t P = std::size_t(piece.cell);
                const WallFace& wall = wallFaces[std::size_t(surfaceOf[P])];
                const std::array<double, 9>& H = wall.surface.hessian;
                const Vec3 g = wall.surfaceNormal + times(H, piece.centre - wall.surface.foot);
                const double gb = dot(g, piece.db), gc = dot(g, piece.dc);
                const double c00 = pc - 0.5 * (gb + gc), c10 = c00 + gb, c01 = c00 + gc, c11 = c00 + gb + gc;
                part = 0.5 * (positiveFraction(c00, c10, c11) + positiveFraction(c00, c11, c01));
                const double lb = length(piece.db), lc = length(piece.dc);
                const double slope = std::hypot(gb / lb, gc / lc);
                if (slope > 0 && part > 0 && part < 1) {
                    const Vec3 r00 = -0.5 * (piece.db + piece.dc), r10 = r00 + piece.db, r01 = r00 + piece.dc, r11 = r10 + piece.dc;
                    auto bend = [&](const Vec3& r) { return 0.5 * dot(r, times(H, r)); };
                    double shift = 0;
                    auto crossing = [&](const Vec3* r, const double* v) {
                        Vec3 ends[2];
                        int found = 0;
                        for (int i = 0; i < 3 && found < 2; ++i) {
                            const int j = (i + 1) % 3;
                            if ((v[i] > 0) != (v[j] > 0)) ends[found++] = r[i] + (r[j] - r[i]) * (v[i] / (v[i] - v[j]));
                        }
                        if (found < 2) return;
                        const double len = length(ends[1] - ends[0]);
                        shift += len * (bend(ends[0]) + 4 * bend(0.5 * (ends[0] + ends[1])) + bend(ends[1])) / 6;
                    };
                    const Vec3 ta[3] = {r00, r10, r11}, tb[3] = {r00, r11, r01};
                    const double va[3] = {c00, c10, c11}, vb[3] = {c00, c11, c01};
                    crossing(ta, va);
                    crossing(tb, vb);
                    part = std::clamp(part + shift / (slope * lb * lc), 0.0, 1.0);
                }
            }
            fluid += piece.strip < 0 ? part : part / stripClaims[std::size_t(piece.strip)];
        }
        // A face the solid closes entirely keeps a sliver, so no cell is cut off from the rest.
        const double aperture = std::max(fluid, 0.02);
        if (aperture == 1) continue;
        if (ref >= 0) {
            auto& face = mesh.internal[std::size_t(ref)];
            face.area = face.area * aperture;
            face.coefficient *= aperture;
            face.correction = face.correction * aperture;
        } else {
            auto& face = mesh.boundary[std::size_t(~ref)];
            face.area = face.area * aperture;
            face.shearArea *= aperture;
        }
    }
    });
    fluidVolumes(mesh, wallFaces, surfaceOf, extents, geometry, periodicShifts);
}

}  // namespace

std::size_t applyImmersedWallDistances(FvMesh& mesh, const std::string& patch, const LevelSet& geometry, const std::vector<Vec3>& periodicShifts) {
    const int p = mesh.findPatch(patch);
    if (p < 0) return 0;
    const auto& faces = mesh.patches[std::size_t(p)].faces;
    std::vector<Vec3> centres(faces.size()), faceCentres(faces.size());
    for (std::size_t k = 0; k < faces.size(); ++k) {
        centres[k] = mesh.centre[std::size_t(mesh.boundary[std::size_t(faces[k])].owner)];
        faceCentres[k] = mesh.boundary[std::size_t(faces[k])].centre;
    }
    // The solid is the union of the geometry and its periodic images: the distance is the
    // smallest over them, the normal that of the nearest.
    std::vector<float> phi, phiFace;
    geometry.signedDistances(centres, phi);
    geometry.signedDistances(faceCentres, phiFace);
    std::vector<Vec3> nearest(faces.size(), Vec3{0, 0, 0});
    // An image can only be nearer where the shifted point falls in the level set's band box:
    // outside it the sample reads +halfWidth, which no sample exceeds. Only those few points
    // (near the periodic boundaries) are queried again.
    const Aabb band = geometry.bandBounds();
    for (const Vec3& shift : periodicShifts) {
        std::vector<std::size_t> near;
        std::vector<Vec3> moved, movedFaces;
        for (std::size_t k = 0; k < faces.size(); ++k)
            if (band.contains(centres[k] + shift) || band.contains(faceCentres[k] + shift)) {
                near.push_back(k);
                moved.push_back(centres[k] + shift);
                movedFaces.push_back(faceCentres[k] + shift);
            }
        if (near.empty()) continue;
        std::vector<float> e, eFace;
        geometry.signedDistances(moved, e);
        geometry.signedDistances(movedFaces, eFace);
        for (std::size_t j = 0; j < near.size(); ++j) {
            const std::size_t k = near[j];
            if (e[j] < phi[k]) { phi[k] = e[j]; nearest[k] = shift; }
            phiFace[k] = std::min(phiFace[k], eFace[j]);
        }
    }
    std::vector<Vec3> where = centres;
    for (std::size_t k = 0; k < faces.size(); ++k) where[k] += nearest[k];
    std::vector<Vec3> grad;
    geometry.normals(where, grad);
    const double saturated = 0.999 * geometry.halfWidth();
    // First pass: which faces take the immersed wall, and where each face's normal line meets
    // the surface (this far beyond the face; negative: before it).
    std::vector<char> immersed(faces.size(), 0);
    std::vector<double> beyond(faces.size(), 0.0);
    std::vector<Vec3> wallPoints(faces.size());
    for (std::size_t k = 0; k < faces.size(); ++k) {
        const FvMesh::BoundaryFace& b = mesh.boundary[std::size_t(faces[k])];
        const Vec3 n = normalized(b.area);  // from the fluid cell into the solid
        const double cosine = -dot(normalized(grad[k]), n);
        // A centre at the band's edge reads the saturated +halfWidth, not its distance: such a
        // face keeps the castellated wall (a level set finer than the mesh needs a wider band).
        if (!(phi[k] >= 0) || !(phi[k] < saturated) || cosine <= 0 || length(grad[k]) == 0) continue;
        immersed[k] = 1;
        beyond[k] = std::clamp(double(phiFace[k]) / cosine, -b.distance, b.distance);
        wallPoints[k] = b.centre + n * beyond[k] + nearest[k];
    }
    // The surface's normal where the face's line meets it gives the face's share of the true
    // wall area. The cell centre's normal would not: from the centre, one cell off the wall,
    // the normal is turned towards the face's own direction, and the staircase's projected
    // area came out 0.25 h / R too large on a cylinder (0.6 % of the area at 16 cells per
    // radius, all of it excess shear).
    std::vector<Vec3> wallGrad;
    geometry.normals(wallPoints, wallGrad);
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
        if (immersed[k] && !firstOfCell[k]) surfaces[k] = surfaces[std::size_t(representative[std::size_t(mesh.boundary[std::size_t(faces[k])].owner)])];
    std::size_t changed = 0;
    std::vector<WallFace> wallFaces;
    for (std::size_t k = 0; k < faces.size(); ++k) {
        if (!immersed[k]) continue;
        FvMesh::BoundaryFace& b = mesh.boundary[std::size_t(faces[k])];
        const Vec3 n = normalized(b.area);
        const double h = b.distance;         // to the castellated face
        const Vec3 ns = normalized(grad[k]);  // surface normal at the cell, into the fluid
        const double wallCosine = length(wallGrad[k]) > 0 ? std::max(-dot(normalized(wallGrad[k]), n), 0.0) : -dot(ns, n);
        b.wallNormal = ns;
        b.distance = std::clamp(double(phi[k]), 0.02 * h, 2.0 * h);
        // The profile through the cell is curved by the wall's own curvature too: at a no-slip
        // wall nu u'' = dp/ds - nu kappa u' (kappa = div n, 1/R outside a cylinder), so the
        // slope from the centre's velocity is u_P / (d (1 - kappa d / 2)) less the pressure
        // term; both scale with the shear area. Without it the shear on a cylinder was
        // d / 2R low, a cell position's worth of noise.
        const double bend = std::clamp(0.5 * surfaces[k].curvature() * b.distance, -0.5, 0.5);
        b.shearArea = length(b.area) * wallCosine / (1 - bend);
        b.wallPoint = b.centre + n * beyond[k];
        SurfacePatch surface = surfaces[k];
        surface.foot -= nearest[k];  // back to the cell's own frame
        wallFaces.push_back({b.owner, n, length(b.area), ns, surface, b.centre, double(phi[k])});
        ++changed;
    }
    applyFaceApertures(mesh, p, wallFaces, geometry, periodicShifts);
    return changed;
}

}  // namespace flowsculpt::solver
