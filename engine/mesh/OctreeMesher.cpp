// FlowSculpt — octree mesher. Octree sets are sorted vectors of Morton keys per level
// (level-local coordinates); children of a sorted parent list come out sorted, and set
// algebra is merging. Faces are built in parallel per chunk of leaves and concatenated, which
// gives OpenFOAM's upper-triangular internal-face order directly.

#include "engine/mesh/OctreeMesher.h"

#include "engine/core/Error.h"
#include "engine/core/Progress.h"
#include "engine/geometry/LevelSet.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <numeric>
#include <unordered_map>

namespace flowsculpt {

const char* boxFaceName(int face) {
    static const char* names[6] = {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};
    return face >= 0 && face < 6 ? names[face] : "?";
}

std::uint64_t physicalMemoryBytes() {
    std::ifstream in("/proc/meminfo");
    std::string key;
    std::uint64_t kb = 0;
    while (in >> key >> kb) {
        if (key == "MemTotal:") return kb * 1024;
        in.ignore(256, '\n');
    }
    return 8ull << 30;
}

int MesherSettings::finestLevel() const {
    int finest = levels;
    for (const RefinementBox& r : refine) finest = std::max(finest, r.level);
    return finest;
}

void MesherSettings::validate() const {
    if (domain.empty() || !(domain.min.x < domain.max.x && domain.min.y < domain.max.y &&
                            domain.min.z < domain.max.z))
        throw ConfigError("domain.max", "domain: min must be below max in every direction");
    for (int a = 0; a < 3; ++a)
        if (cells[std::size_t(a)] < 1)
            throw ConfigError("domain.cells", "domain.cells: every count must be at least 1");
    if (levels < 0 || levels > 16)
        throw ConfigError("domain.levels", "domain.levels must be between 0 and 16");
    if (buffer < 0 || buffer > 64)
        throw ConfigError("domain.buffer", "domain.buffer must be between 0 and 64");
    const int maxCells = *std::max_element(cells.begin(), cells.end());
    if ((std::int64_t(maxCells) << finestLevel()) >= (1 << 21) - 1)
        throw ConfigError("domain.levels", "domain: cells x 2^(finest level) must stay below "
                                           "2097151 per direction");
    for (std::size_t i = 0; i < refine.size(); ++i) {
        const RefinementBox& r = refine[i];
        const std::string key = "refine[" + std::to_string(i + 1) + "]";
        if (r.box.empty() ||
            !(r.box.min.x < r.box.max.x && r.box.min.y < r.box.max.y && r.box.min.z < r.box.max.z))
            throw ConfigError(key + ".max", "refine: min must be below max in every direction");
        if (r.level < 0 || r.level > 16)
            throw ConfigError(key + ".level", "refine.level must be between 0 and 16");
    }
    for (const auto& p : periodic) {
        if (p[0] < 0 || p[0] > 5 || p[1] < 0 || p[1] > 5 || p[0] / 2 != p[1] / 2 || p[0] == p[1])
            throw ConfigError(
                "domain.periodic",
                "periodic pairs must be opposite faces of the domain box (e.g. ymin, ymax)");
    }
    for (std::size_t i = 0; i < facePatches.size(); ++i) {
        const FacePatch& p = facePatches[i];
        const std::string key = "domain.patch[" + std::to_string(i + 1) + "]";
        if (p.face < 0 || p.face > 5)
            throw ConfigError(key + ".face", key + ".face must be a box face");
        for (const auto& pair : periodic)
            if (pair[0] == p.face || pair[1] == p.face)
                throw ConfigError(key + ".face", key + ": face " + boxFaceName(p.face) +
                                                     " is periodic; it cannot hold a patch");
        const int a = p.face / 2;
        for (int b : {(a + 1) % 3, (a + 2) % 3})
            if (!(p.rectangle.max[b] > domain.min[b] && p.rectangle.min[b] < domain.max[b] &&
                  p.rectangle.min[b] < p.rectangle.max[b]))
                throw ConfigError(key + ".min", key + ": the rectangle lies outside face " +
                                                    std::string(boxFaceName(p.face)));
    }
    if (seed && !domain.contains(*seed))
        throw ConfigError("domain.seed", "domain.seed lies outside the domain box");
    if (planarAxis >= 0) {
        if (planarAxis > 2) throw ConfigError("domain.planar", "domain.planar must be x, y or z");
        if (cells[std::size_t(planarAxis)] != 1)
            throw ConfigError("domain.planar",
                              "domain.planar: a planar mesh has exactly one cell along its axis");
        if (planarAxis != 2)
            throw ConfigError("domain.planar",
                              "domain.planar: only z is supported (one cell thick along z)");
    }
}

std::vector<CellField> OctreeMesh::cellFields() const {
    std::vector<CellField> f(4);
    f[0].name = "level";
    f[1].name = "zone";
    f[2].name = "cut";
    f[3].name = "distance";
    for (std::size_t c = 0; c < level.size(); ++c) {
        f[0].values.push_back(level[c]);
        f[1].values.push_back(solid[c]);
        f[2].values.push_back(cut[c]);
        f[3].values.push_back(distance[c]);
    }
    return f;
}

namespace {

using Keys = std::vector<std::uint64_t>;
using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------------------------------------
// Morton codes (21 bits per axis)
// ---------------------------------------------------------------------------------------------

inline std::uint64_t spread3(std::uint64_t x) {
    x &= 0x1fffff;
    x = (x | x << 32) & 0x1f00000000ffffull;
    x = (x | x << 16) & 0x1f0000ff0000ffull;
    x = (x | x << 8) & 0x100f00f00f00f00full;
    x = (x | x << 4) & 0x10c30c30c30c30c3ull;
    x = (x | x << 2) & 0x1249249249249249ull;
    return x;
}
inline std::uint64_t compact3(std::uint64_t x) {
    x &= 0x1249249249249249ull;
    x = (x ^ (x >> 2)) & 0x10c30c30c30c30c3ull;
    x = (x ^ (x >> 4)) & 0x100f00f00f00f00full;
    x = (x ^ (x >> 8)) & 0x1f0000ff0000ffull;
    x = (x ^ (x >> 16)) & 0x1f00000000ffffull;
    x = (x ^ (x >> 32)) & 0x1fffffull;
    return x;
}
struct Ijk {
    std::int64_t v[3];
};
inline std::uint64_t encode(std::int64_t i, std::int64_t j, std::int64_t k) {
    return spread3(std::uint64_t(i)) | (spread3(std::uint64_t(j)) << 1) |
           (spread3(std::uint64_t(k)) << 2);
}
inline std::uint64_t encode(const Ijk& c) { return encode(c.v[0], c.v[1], c.v[2]); }
inline Ijk decode(std::uint64_t m) {
    return {{std::int64_t(compact3(m)), std::int64_t(compact3(m >> 1)),
             std::int64_t(compact3(m >> 2))}};
}

void sortUnique(Keys& k, bool threaded) {
    if (threaded && k.size() > 100000)
        tbb::parallel_sort(k.begin(), k.end());
    else
        std::sort(k.begin(), k.end());
    k.erase(std::unique(k.begin(), k.end()), k.end());
}
Keys setUnion(const Keys& a, const Keys& b) {
    Keys out;
    out.reserve(a.size() + b.size());
    std::set_union(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
    return out;
}
Keys setIntersection(const Keys& a, const Keys& b) {
    Keys out;
    std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
    return out;
}
Keys setDifference(const Keys& a, const Keys& b) {
    Keys out;
    std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
    return out;
}
bool contains(const Keys& sorted, std::uint64_t k) {
    return std::binary_search(sorted.begin(), sorted.end(), k);
}

/// Index space of the octree: base cell counts, finest level, periodic axes.
struct Lattice {
    std::array<std::int64_t, 3> base{};
    int L = 0;
    std::array<bool, 3> periodic{};
    std::array<bool, 3> refines{true, true, true};  ///< false along a planar mesh's axis
    Vec3 origin;
    Vec3 baseSize;  ///< level-0 cell size per axis
    std::int64_t extent(int a, int level) const {
        return base[std::size_t(a)] << (refines[std::size_t(a)] ? level : 0);
    }
    /// Edge of a level-l cell along axis a, in finest-lattice units.
    std::int64_t size(int a, int level) const {
        return refines[std::size_t(a)] ? std::int64_t(1) << (L - level) : 1;
    }
    /// Moves coordinate c along axis a by delta at `level`; false when it leaves a
    /// non-periodic domain (periodic axes wrap).
    bool shift(Ijk& c, int a, std::int64_t delta, int level) const {
        const std::int64_t n = extent(a, level);
        std::int64_t v = c.v[a] + delta;
        if (v < 0 || v >= n) {
            if (!periodic[std::size_t(a)]) return false;
            v = ((v % n) + n) % n;
        }
        c.v[a] = v;
        return true;
    }
    Vec3 cellSize(int level) const {
        Vec3 h = baseSize;
        for (int a = 0; a < 3; ++a)
            if (refines[std::size_t(a)]) h[a] /= double(1 << level);
        return h;
    }
    double finestUnit(int a) const {
        return refines[std::size_t(a)] ? baseSize[a] / double(1 << L) : baseSize[a];
    }
    Vec3 latticePoint(std::int64_t i, std::int64_t j, std::int64_t k) const {
        return {origin.x + double(i) * finestUnit(0), origin.y + double(j) * finestUnit(1),
                origin.z + double(k) * finestUnit(2)};
    }
};

/// Chebyshev dilation by `radius` cells (separable: one axis at a time).
Keys dilate(const Keys& in, int radius, int level, const Lattice& g, bool threaded) {
    Keys cur = in;
    if (radius <= 0) return cur;
    for (int a = 0; a < 3; ++a) {
        Keys next;
        next.reserve(cur.size() * std::size_t(2 * radius + 1));
        for (std::uint64_t k : cur) {
            const Ijk c = decode(k);
            for (int d = -radius; d <= radius; ++d) {
                Ijk n = c;
                if (g.shift(n, a, d, level)) next.push_back(encode(n));
            }
        }
        sortUnique(next, threaded);
        cur.swap(next);
    }
    return cur;
}

Keys faceNeighbours(const Keys& in, int level, const Lattice& g, bool threaded) {
    Keys out;
    out.reserve(in.size() * 6);
    for (std::uint64_t k : in) {
        const Ijk c = decode(k);
        for (int a = 0; a < 3; ++a)
            for (int s : {-1, 1}) {
                Ijk n = c;
                if (g.shift(n, a, s, level)) out.push_back(encode(n));
            }
    }
    sortUnique(out, threaded);
    return out;
}

/// Children in Morton order; a planar mesh (one layer, z = 0 at every level) has four.
Keys children(const Keys& parents, bool planar) {
    const int n = planar ? 4 : 8;
    Keys out(parents.size() * std::size_t(n));
    for (std::size_t i = 0; i < parents.size(); ++i)
        for (int c = 0; c < n; ++c)
            out[std::size_t(n) * i + std::size_t(c)] = (parents[i] << 3) | std::uint64_t(c);
    return out;  // sorted because the parents are
}

Keys parentsOf(const Keys& cells, bool threaded) {
    Keys out(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) out[i] = cells[i] >> 3;
    sortUnique(out, threaded);
    return out;
}

/// Makes a set closed under the periodic image of its boundary layers, so both faces of a
/// periodic pair are refined alike.
void symmetrisePeriodic(Keys& set, int level, const Lattice& g, bool threaded) {
    Keys images;
    for (std::uint64_t k : set) {
        const Ijk c = decode(k);
        for (int a = 0; a < 3; ++a) {
            if (!g.periodic[std::size_t(a)]) continue;
            const std::int64_t n = g.extent(a, level);
            if (c.v[a] == 0 || c.v[a] == n - 1) {
                Ijk m = c;
                m.v[a] = n - 1 - c.v[a];
                images.push_back(encode(m));
            }
        }
    }
    if (images.empty()) return;
    sortUnique(images, threaded);
    set = setUnion(set, images);
}

/// Open-addressing hash from a 64-bit key to a 32-bit index (keys unique, never ~0).
/// insert() may run concurrently (slots are claimed with a compare-and-swap).
class KeyIndex {
public:
    explicit KeyIndex(std::size_t n) {
        std::size_t cap = 16;
        while (cap < 2 * n + 16) cap <<= 1;
        keys_.assign(cap, kEmpty);
        values_.assign(cap, 0);
        mask_ = cap - 1;
    }
    void insert(std::uint64_t key, std::uint32_t value) {
        std::size_t h = hash(key);
        for (;;) {
            std::uint64_t expected = kEmpty;
            if (__atomic_compare_exchange_n(&keys_[h], &expected, key, false, __ATOMIC_RELAXED,
                                            __ATOMIC_RELAXED) ||
                expected == key) {
                values_[h] = value;
                return;
            }
            h = (h + 1) & mask_;
        }
    }
    /// Returns UINT32_MAX when absent.
    std::uint32_t find(std::uint64_t key) const {
        std::size_t h = hash(key);
        while (keys_[h] != kEmpty) {
            if (keys_[h] == key) return values_[h];
            h = (h + 1) & mask_;
        }
        return UINT32_MAX;
    }

private:
    static constexpr std::uint64_t kEmpty = ~0ull;
    std::size_t hash(std::uint64_t k) const {
        return std::size_t((k * 0x9E3779B97F4A7C15ull) >> 21) & mask_;
    }
    std::vector<std::uint64_t> keys_;
    std::vector<std::uint32_t> values_;
    std::size_t mask_ = 0;
};

/// LSD radix sort of 64-bit keys with 11-bit digits; passes where every key has the same
/// digit are skipped. Then duplicates are removed.
void radixSortUnique(Keys& keys) {
    constexpr int kBits = 11, kBuckets = 1 << kBits;
    Keys tmp(keys.size());
    std::uint64_t all = 0;
    for (std::uint64_t k : keys) all |= k;
    for (int shift = 0; shift < 64 && (all >> shift) != 0; shift += kBits) {
        std::vector<std::size_t> count(kBuckets + 1, 0);
        for (std::uint64_t k : keys) ++count[((k >> shift) & (kBuckets - 1)) + 1];
        bool trivial = false;
        for (int b = 1; b <= kBuckets; ++b)
            trivial = trivial || count[std::size_t(b)] == keys.size();
        if (trivial) continue;
        for (int b = 0; b < kBuckets; ++b) count[std::size_t(b) + 1] += count[std::size_t(b)];
        for (std::uint64_t k : keys) tmp[count[(k >> shift) & (kBuckets - 1)]++] = k;
        keys.swap(tmp);
    }
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
}

/// Index of lattice points (finest-level integer coordinates): a dense array when the
/// lattice is small compared with the mesh (direct reads), else a hash. The dense array is
/// laid out in 8x8x8 bricks, so the corners of leaves visited in Morton order stay in cache.
class LatticeMap {
public:
    LatticeMap(const std::array<std::int64_t, 3>& dims, bool dense, std::size_t expected)
        : dims_(dims), dense_(dense), hash_(dense ? 1 : expected) {
        for (int a = 0; a < 3; ++a) bricks_[std::size_t(a)] = (dims[std::size_t(a)] + 7) / 8;
        if (dense_)
            table_.assign(std::size_t(bricks_[0] * bricks_[1] * bricks_[2] * 512), UINT32_MAX);
    }
    bool dense() const { return dense_; }
    std::size_t linear(std::int64_t i, std::int64_t j, std::int64_t k) const {
        const std::int64_t brick = ((k >> 3) * bricks_[1] + (j >> 3)) * bricks_[0] + (i >> 3);
        return std::size_t(brick * 512 + (((k & 7) * 8 + (j & 7)) * 8 + (i & 7)));
    }
    std::uint32_t find(std::int64_t i, std::int64_t j, std::int64_t k) const {
        if (dense_) {
            if (i < 0 || j < 0 || k < 0 || i >= dims_[0] || j >= dims_[1] || k >= dims_[2])
                return UINT32_MAX;
            return table_[linear(i, j, k)];
        }
        return hash_.find(encode(i, j, k));
    }
    std::uint32_t find(const std::int64_t c[3]) const { return find(c[0], c[1], c[2]); }
    void insert(std::int64_t i, std::int64_t j, std::int64_t k, std::uint32_t v) {
        if (dense_)
            table_[linear(i, j, k)] = v;
        else
            hash_.insert(encode(i, j, k), v);
    }
    std::vector<std::uint32_t>& table() { return table_; }
    const std::array<std::int64_t, 3>& bricks() const { return bricks_; }

private:
    std::array<std::int64_t, 3> dims_;
    std::array<std::int64_t, 3> bricks_{};
    bool dense_;
    KeyIndex hash_;
    std::vector<std::uint32_t> table_;
};

struct Leaf {
    std::uint64_t anchor;  ///< Morton code of the min corner on the finest lattice
    std::uint8_t level;
};

/// Signed distance with periodic images of the geometry (a blade crossing a periodic
/// boundary reappears on the other side).
std::vector<float> sampleDistance(const LevelSet& geometry, const std::vector<Vec3>& points,
                                  const Lattice& g, const Aabb& domain) {
    std::vector<float> d;
    geometry.signedDistances(points, d);
    // An image is sampled only where the shifted point falls in the level set's band box:
    // elsewhere it reads +halfWidth, which no sample exceeds, so the minimum is unchanged.
    const Aabb band = geometry.bandBounds();
    for (int a = 0; a < 3; ++a) {
        if (!g.periodic[std::size_t(a)]) continue;
        const double period = domain.max[a] - domain.min[a];
        for (double s : {-period, period}) {
            std::vector<std::size_t> near;
            std::vector<Vec3> shifted;
            for (std::size_t i = 0; i < points.size(); ++i) {
                Vec3 p = points[i];
                p[a] += s;
                if (band.contains(p)) {
                    near.push_back(i);
                    shifted.push_back(p);
                }
            }
            if (near.empty()) continue;
            std::vector<float> e;
            geometry.signedDistances(shifted, e);
            for (std::size_t j = 0; j < near.size(); ++j) d[near[j]] = std::min(d[near[j]], e[j]);
        }
    }
    return d;
}

/// Union-find with path halving.
struct DisjointSets {
    std::vector<std::int32_t> parent;
    explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
    std::int32_t find(std::int32_t x) {
        while (parent[std::size_t(x)] != x) {
            parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
            x = parent[std::size_t(x)];
        }
        return x;
    }
    void unite(std::int32_t a, std::int32_t b) {
        a = find(a);
        b = find(b);
        if (a != b) parent[std::size_t(std::max(a, b))] = std::min(a, b);
    }
};

constexpr double kBytesPerCell = 320.0;  // VolumeMesh + per-cell data + build temporaries

double budgetOf(const MesherSettings& s) {
    return s.memoryBudgetBytes > 0 ? s.memoryBudgetBytes : 0.75 * double(physicalMemoryBytes());
}

std::string mib(double bytes) { return std::to_string(std::int64_t(bytes / 1048576.0)) + " MiB"; }

}  // namespace

std::uint64_t estimateMeshMemory(const LevelSet& geometry, const MesherSettings& s) {
    return std::uint64_t(estimateMeshCells(geometry, s) * kBytesPerCell);
}

double estimateMeshCells(const LevelSet& geometry, const MesherSettings& s) {
    // Base cells, plus per refinement level: the cells the surface cuts (about 1.5 per cell
    // area for a plane in general orientation) grown by the buffer, times the children each
    // adds (7 in an octree, 3 in a planar quadtree).
    double cells = double(s.cells[0]) * s.cells[1] * s.cells[2];
    // Only the surface inside the domain is meshed: a slab's cylinder that reaches beyond both
    // faces, counted whole, refused level 7 of the Schäfer–Turek slab (279,021 cells) with an
    // estimate of 27.8 GiB. The part inside is estimated from the overlap of the bounding boxes
    // along each axis.
    double area = geometry.empty() ? 0.0 : geometry.area();
    if (area > 0) {
        const Aabb g = geometry.bounds();
        for (int a = 0; a < 3; ++a) {
            const double extent = g.max[a] - g.min[a];
            if (!(extent > 0)) continue;
            const double overlap =
                std::min(g.max[a], s.domain.max[a]) - std::max(g.min[a], s.domain.min[a]);
            area *= std::clamp(overlap / extent, 0.0, 1.0);
        }
    }
    const Vec3 size0{(s.domain.max.x - s.domain.min.x) / s.cells[0],
                     (s.domain.max.y - s.domain.min.y) / s.cells[1],
                     (s.domain.max.z - s.domain.min.z) / s.cells[2]};
    const int planar = s.planarAxis;
    for (int l = 0; l < s.levels; ++l) {
        const double f = double(1 << l);
        if (planar < 0) {
            const double cellArea =
                (size0.x * size0.y + size0.y * size0.z + size0.z * size0.x) / 3.0 / (f * f);
            cells += 7.0 * 1.5 * (2 * s.buffer + 1) * area / cellArea;
        } else {
            // One cell thick: the surface's trace on the plane, in cell sizes of the plane.
            const int i = (planar + 1) % 3, j = (planar + 2) % 3;
            const double h = 0.5 * (size0[i] + size0[j]) / f;
            cells += 3.0 * 1.5 * (2 * s.buffer + 1) * area /
                     (s.domain.max[planar] - s.domain.min[planar]) / h;
        }
    }
    for (const RefinementBox& r : s.refine) {
        Aabb b = r.box;
        b.min = max(b.min, s.domain.min);
        b.max = min(b.max, s.domain.max);
        if (b.empty()) continue;
        const Vec3 e = b.extent();
        const double f = double(1 << std::min(r.level, 20));
        cells += e.x * e.y * e.z / (size0.x * size0.y * size0.z) * f * f * (planar < 0 ? f : 1.0);
    }
    return cells;
}

std::vector<Vec3> periodicShifts(const MesherSettings& s) {
    std::vector<Vec3> shifts;
    for (const auto& pair : s.periodic) {
        const int axis = pair[0] / 2;
        const double period = s.domain.max[axis] - s.domain.min[axis];
        for (double sign : {-1.0, 1.0}) {
            Vec3 shift{0, 0, 0};
            shift[axis] = sign * period;
            shifts.push_back(shift);
        }
    }
    return shifts;
}

namespace {

/// The lattice of the settings: base cells, finest level, periodic and planar axes.
Lattice latticeOf(const MesherSettings& s) {
    Lattice g;
    for (int a = 0; a < 3; ++a) g.base[std::size_t(a)] = s.cells[std::size_t(a)];
    g.L = s.finestLevel();
    for (const auto& p : s.periodic) g.periodic[std::size_t(p[0] / 2)] = true;
    if (s.planarAxis >= 0) g.refines[std::size_t(s.planarAxis)] = false;
    g.origin = s.domain.min;
    g.baseSize = {(s.domain.max.x - s.domain.min.x) / s.cells[0],
                  (s.domain.max.y - s.domain.min.y) / s.cells[1],
                  (s.domain.max.z - s.domain.min.z) / s.cells[2]};
    return g;
}

/// Stage "surface_marks": per level, the cells holding points of the zero level set (and of
/// its periodic images inside the domain).
std::vector<Keys> surfaceCells(const LevelSet& geometry, const MesherSettings& s, const Lattice& g,
                               bool threaded) {
    const int L = g.L;
    std::vector<Vec3> surface = geometry.surfacePoints();
    for (int a = 0; a < 3; ++a) {
        if (!g.periodic[std::size_t(a)]) continue;
        const double period = s.domain.max[a] - s.domain.min[a];
        const std::size_t n = surface.size();
        for (std::size_t i = 0; i < n; ++i)
            for (double sh : {-period, period}) {
                Vec3 p = surface[i];
                p[a] += sh;
                if (s.domain.contains(p)) surface.push_back(p);
            }
    }
    std::vector<Keys> cutKeys(std::size_t(L) + 1);
    {
        // Finest lattice coordinates once; each level is a shift away.
        Keys fine;
        fine.reserve(surface.size());
        for (const Vec3& p : surface) {
            if (!s.domain.contains(p)) continue;
            std::int64_t c[3];
            bool ok = true;
            for (int a = 0; a < 3; ++a) {
                const double u = (p[a] - g.origin[a]) / g.finestUnit(a);
                c[a] = std::min<std::int64_t>(std::int64_t(std::floor(u)), g.extent(a, L) - 1);
                ok = ok && c[a] >= 0;
            }
            if (ok) fine.push_back(encode(c[0], c[1], c[2]));
        }
        sortUnique(fine, threaded);
        for (int l = L; l >= 0; --l) {
            cutKeys[std::size_t(l)] = fine;
            for (std::uint64_t& k : fine) k >>= 3;
            fine.erase(std::unique(fine.begin(), fine.end()), fine.end());
        }
    }
    return cutKeys;
}

/// The octree as sets of Morton keys per level: the cells that exist and those refined.
struct Refinement {
    std::vector<Keys> exist, refined;
};

/// Stage "refine": top-down, each level's cells refined where the surface (grown by
/// `buffer` cells) or a refinement box asks for more, alike on both sides of periodic pairs.
/// @throws BudgetError when the cells so far exceed the budget
Refinement refineTopDown(const std::vector<Keys>& cutKeys, const MesherSettings& s,
                         const Lattice& g, double budget, bool threaded, Progress* progress) {
    const int L = g.L;
    const bool planar = s.planarAxis >= 0;
    Refinement tree;
    std::vector<Keys>& exist = tree.exist;
    std::vector<Keys>& refined = tree.refined;
    exist.resize(std::size_t(L) + 1);
    refined.resize(std::size_t(L) + 1);
    {
        Keys& base = exist[0];
        base.reserve(std::size_t(g.base[0] * g.base[1] * g.base[2]));
        for (std::int64_t i = 0; i < g.base[0]; ++i)
            for (std::int64_t j = 0; j < g.base[1]; ++j)
                for (std::int64_t k = 0; k < g.base[2]; ++k) base.push_back(encode(i, j, k));
        sortUnique(base, threaded);
    }
    double leafEstimate = double(exist[0].size());
    for (int l = 0; l < L; ++l) {
        progress::checkCancelled(progress);
        // The surface refines up to `levels`; boxes may go further.
        Keys want =
            l < s.levels ? dilate(cutKeys[std::size_t(l)], s.buffer, l, g, threaded) : Keys{};
        for (const RefinementBox& r : s.refine) {
            if (r.level <= l) continue;
            const Vec3 h = g.cellSize(l);
            std::int64_t lo[3], hi[3];
            bool any = true;
            for (int a = 0; a < 3; ++a) {
                lo[a] = std::max<std::int64_t>(
                    0, std::int64_t(std::floor((r.box.min[a] - g.origin[a]) / h[a])));
                hi[a] = std::min<std::int64_t>(
                    g.extent(a, l) - 1,
                    std::int64_t(std::ceil((r.box.max[a] - g.origin[a]) / h[a])) - 1);
                any = any && lo[a] <= hi[a];
            }
            if (!any) continue;
            Keys box;
            for (std::int64_t i = lo[0]; i <= hi[0]; ++i)
                for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
                    for (std::int64_t k = lo[2]; k <= hi[2]; ++k) box.push_back(encode(i, j, k));
            sortUnique(box, threaded);
            want = setUnion(want, box);
        }
        refined[std::size_t(l)] = setIntersection(want, exist[std::size_t(l)]);
        symmetrisePeriodic(refined[std::size_t(l)], l, g, threaded);
        refined[std::size_t(l)] = setIntersection(refined[std::size_t(l)], exist[std::size_t(l)]);
        exist[std::size_t(l) + 1] = children(refined[std::size_t(l)], planar);
        leafEstimate += 7.0 * double(refined[std::size_t(l)].size());
        if (leafEstimate * kBytesPerCell > budget)
            throw BudgetError("mesh needs about " + mib(leafEstimate * kBytesPerCell) + " for " +
                              std::to_string(std::int64_t(leafEstimate)) + " cells at level " +
                              std::to_string(l + 1) + ", more than the budget of " + mib(budget));
    }
    return tree;
}

/// Stage "balance": 2:1 across faces, bottom-up. Every refined cell needs its six face
/// neighbours to exist at its level; a missing one means the coarser leaf covering it must be
/// refined, which may cascade downward.
void balanceTwoToOne(Refinement& tree, const Lattice& g, bool planar, bool threaded) {
    const int L = g.L;
    std::vector<Keys>& exist = tree.exist;
    std::vector<Keys>& refined = tree.refined;
    std::vector<Keys> pending(std::size_t(L) + 1);
    for (int l = L - 1; l >= 1; --l) {
        Keys need = faceNeighbours(refined[std::size_t(l)], l, g, threaded);
        need = setUnion(need, pending[std::size_t(l)]);
        const Keys missing = setDifference(need, exist[std::size_t(l)]);
        if (missing.empty()) continue;
        Keys parents = parentsOf(missing, threaded);
        symmetrisePeriodic(parents, l - 1, g, threaded);
        refined[std::size_t(l) - 1] = setUnion(refined[std::size_t(l) - 1], parents);
        pending[std::size_t(l) - 1] = setUnion(pending[std::size_t(l) - 1],
                                               setDifference(parents, exist[std::size_t(l) - 1]));
    }
    // Rebuild the existing cells from the final refinement, top-down.
    for (int l = 0; l < L; ++l) {
        refined[std::size_t(l)] = setIntersection(refined[std::size_t(l)], exist[std::size_t(l)]);
        exist[std::size_t(l) + 1] = children(refined[std::size_t(l)], planar);
    }
}

/// Stage "leaves": the leaves of the octree in Morton order, and their count per level.
/// @throws BudgetError beyond the budget or 2^31 cells
std::vector<Leaf> leavesOf(Refinement tree, const Lattice& g, double budget,
                           std::vector<std::int64_t>& cellsPerLevel, bool threaded) {
    const int L = g.L;
    std::vector<Keys>& exist = tree.exist;
    std::vector<Keys>& refined = tree.refined;
    std::vector<Leaf> leaves;
    cellsPerLevel.assign(std::size_t(L) + 1, 0);
    for (int l = 0; l <= L; ++l) {
        const Keys leafKeys = l < L ? setDifference(exist[std::size_t(l)], refined[std::size_t(l)])
                                    : exist[std::size_t(l)];
        cellsPerLevel[std::size_t(l)] = std::int64_t(leafKeys.size());
        for (std::uint64_t k : leafKeys) leaves.push_back({k << (3 * (L - l)), std::uint8_t(l)});
    }
    auto byAnchor = [](const Leaf& a, const Leaf& b) { return a.anchor < b.anchor; };
    if (threaded)
        tbb::parallel_sort(leaves.begin(), leaves.end(), byAnchor);
    else
        std::sort(leaves.begin(), leaves.end(), byAnchor);
    if (double(leaves.size()) * kBytesPerCell > budget)
        throw BudgetError("mesh of " + std::to_string(leaves.size()) + " cells needs about " +
                          mib(double(leaves.size()) * kBytesPerCell) +
                          ", more than the budget of " + mib(budget));
    if (leaves.size() >= std::size_t(INT32_MAX)) throw BudgetError("mesh exceeds 2^31 cells");
    return leaves;
}

/// The finest lattice's extent in points, and whether a dense table of it is affordable
/// (small against the mesh and the budget) rather than a hash.
struct PointLattice {
    std::array<std::int64_t, 3> dims;
    bool dense;
};

PointLattice pointLattice(const Lattice& g, std::size_t nLeaves, double budget) {
    const int L = g.L;
    const std::array<std::int64_t, 3> latticeDims{g.extent(0, L) + 1, g.extent(1, L) + 1,
                                                  g.extent(2, L) + 1};
    const double latticePoints =
        double(latticeDims[0]) * double(latticeDims[1]) * double(latticeDims[2]);
    const bool dense =
        latticePoints <= 24.0 * double(nLeaves) + 1e6 && latticePoints * 8 < 0.25 * budget;
    return {latticeDims, dense};
}

/// The leaf whose min corner is each lattice point.
LatticeMap indexLeaves(const std::vector<Leaf>& leaves, const PointLattice& lattice) {
    const std::size_t nLeaves = leaves.size();
    LatticeMap leafIndex(lattice.dims, lattice.dense, nLeaves);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nLeaves, 16384), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Ijk a = decode(leaves[i].anchor);
            leafIndex.insert(a.v[0], a.v[1], a.v[2], std::uint32_t(i));
        }
    });
    return leafIndex;
}

/// Stage "points": every leaf corner on the finest lattice, numbered in lattice order, into
/// `points`; the map from lattice point to point number.
LatticeMap numberPoints(const std::vector<Leaf>& leaves, const Lattice& g,
                        const PointLattice& lattice, std::vector<Vec3>& points) {
    const std::size_t nLeaves = leaves.size();
    const std::array<std::int64_t, 3>& latticeDims = lattice.dims;
    const bool dense = lattice.dense;
    LatticeMap pointIndex(latticeDims, dense, dense ? 0 : nLeaves * 2);
    auto cornerOfLeaf = [&](std::size_t i, int c) {
        const Ijk a = decode(leaves[i].anchor);
        const int l = leaves[i].level;
        return Ijk{{a.v[0] + ((c & 1) ? g.size(0, l) : 0), a.v[1] + ((c & 2) ? g.size(1, l) : 0),
                    a.v[2] + ((c & 4) ? g.size(2, l) : 0)}};
    };
    if (dense) {
        // Mark every corner (the same value from any thread), then number the marks in
        // lattice order: deterministic, and no sort.
        std::vector<std::uint32_t>& table = pointIndex.table();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nLeaves, 8192), [&](const auto& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                for (int c = 0; c < 8; ++c) {
                    const Ijk q = cornerOfLeaf(i, c);
                    table[pointIndex.linear(q.v[0], q.v[1], q.v[2])] = 0;
                }
        });
        // Numbering in brick order (the table's own order): deterministic, and no sort.
        std::uint32_t next = 0;
        for (std::uint32_t& v : table)
            if (v == 0) v = next++;
        points.resize(next);
        const auto& bricks = pointIndex.bricks();
        tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, bricks[2]), [&](const auto& r) {
            for (std::int64_t bk = r.begin(); bk != r.end(); ++bk)
                for (std::int64_t bj = 0; bj < bricks[1]; ++bj)
                    for (std::int64_t bi = 0; bi < bricks[0]; ++bi)
                        for (int lk = 0; lk < 8; ++lk)
                            for (int lj = 0; lj < 8; ++lj)
                                for (int li = 0; li < 8; ++li) {
                                    const std::int64_t i = bi * 8 + li, j = bj * 8 + lj,
                                                       k = bk * 8 + lk;
                                    if (i >= latticeDims[0] || j >= latticeDims[1] ||
                                        k >= latticeDims[2])
                                        continue;
                                    const std::uint32_t v = table[pointIndex.linear(i, j, k)];
                                    if (v != UINT32_MAX) points[v] = g.latticePoint(i, j, k);
                                }
        });
    } else {
        Keys corners(nLeaves * 8);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nLeaves, 8192), [&](const auto& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                for (int c = 0; c < 8; ++c)
                    corners[8 * i + std::size_t(c)] = encode(cornerOfLeaf(i, c));
        });
        radixSortUnique(corners);
        points.resize(corners.size());
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, corners.size(), 16384),
                          [&](const auto& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const Ijk c = decode(corners[i]);
                pointIndex.insert(c.v[0], c.v[1], c.v[2], std::uint32_t(i));
                points[i] = g.latticePoint(c.v[0], c.v[1], c.v[2]);
            }
        });
    }
    return pointIndex;
}

/// The domain's patches: unique names in box-face order, the index of each box face's patch in
/// `patchOfFace`, periodic pairs as cyclic partners.
/// @throws ConfigError when a periodic pair's faces share a patch name
std::vector<BoundaryPatch> boxPatches(const MesherSettings& s, std::vector<int>& patchOfFace,
                                      std::vector<int>& patchOfFacePatch) {
    patchOfFace.assign(6, 0);
    // Patches: unique names in box-face order; each box face maps to one.
    std::vector<BoundaryPatch> patches;
    for (int f = 0; f < 6; ++f) {
        int found = -1;
        for (std::size_t p = 0; p < patches.size(); ++p)
            if (patches[p].name == s.patchNames[std::size_t(f)]) found = int(p);
        if (found < 0) {
            BoundaryPatch bp;
            bp.name = s.patchNames[std::size_t(f)];
            bp.type = s.patchTypes[std::size_t(f)];
            patches.push_back(bp);
            found = int(patches.size()) - 1;
        }
        patchOfFace[std::size_t(f)] = found;
    }
    for (const auto& pair : s.periodic) {
        BoundaryPatch& a = patches[std::size_t(patchOfFace[std::size_t(pair[0])])];
        BoundaryPatch& b = patches[std::size_t(patchOfFace[std::size_t(pair[1])])];
        if (&a == &b)
            throw ConfigError("domain.periodic",
                              "periodic faces " + std::string(boxFaceName(pair[0])) + " and " +
                                  boxFaceName(pair[1]) + " must have different patch names");
        a.type = b.type = "cyclic";
        a.neighbourPatch = b.name;
        b.neighbourPatch = a.name;
    }
    // Parts of faces: a patch of their own name (or the one that already has it).
    patchOfFacePatch.clear();
    for (const FacePatch& fp : s.facePatches) {
        int found = -1;
        for (std::size_t p = 0; p < patches.size(); ++p)
            if (patches[p].name == fp.name) found = int(p);
        if (found < 0) {
            BoundaryPatch bp;
            bp.name = fp.name;
            bp.type = fp.type;
            patches.push_back(bp);
            found = int(patches.size()) - 1;
        }
        patchOfFacePatch.push_back(found);
    }
    return patches;
}

/// A face as the face stage makes it, before the mesh is assembled.
struct FaceOut {
    std::uint32_t owner;
    std::uint32_t neighbour;  ///< UINT32_MAX for boundary
    std::uint32_t patch;
    std::uint64_t sortKey;       ///< neighbour, or the projected anchor on a periodic patch
    std::uint32_t first, count;  ///< range in the chunk's point list
};
/// The faces of a block of consecutive leaves, each leaf's internal faces in neighbour order.
struct Chunk {
    std::vector<FaceOut> faces;
    std::vector<std::int32_t> pts;
    std::size_t internal = 0, internalPts = 0;
};

/// Stage "faces": every face from its finer side (between equals, the lower-numbered one),
/// with every hanging point of its edges, so a coarse face against four fine cells becomes
/// four faces and no point hangs.
class FaceBuilder {
public:
    FaceBuilder(const std::vector<Leaf>& leaves, const Lattice& g, const LatticeMap& leafIndex,
                const LatticeMap& pointIndex, const std::vector<int>& patchOfFace,
                const std::vector<FacePatch>& facePatches, const std::vector<int>& patchOfFacePatch)
        : leaves_(leaves), g_(g), leafIndex_(leafIndex), pointIndex_(pointIndex),
          patchOfFace_(patchOfFace), facePatches_(facePatches),
          patchOfFacePatch_(patchOfFacePatch) {}

    /// The faces of leaf ci that it owns, into cellFaces (their points into cellPts).
    void cellFaces(std::size_t ci, std::vector<FaceOut>& cellFaces,
                   std::vector<std::int32_t>& cellPts) const;

private:
    /// The hanging points strictly inside the edge from p along +axis of length len, in order.
    /// A hanging point at a quarter implies one at the half (finer cells come in octets), so
    /// recursive midpoints find them all.
    struct EdgeList {
        int n = 0;
        std::int32_t pts[31];
    };
    std::uint32_t pointAt(const std::int64_t c[3]) const { return pointIndex_.find(c); }
    void hangingPoints(const std::int64_t* p, int axis, std::int64_t len, EdgeList& out) const;
    /// Polygon of the square with corners c[u][v] and edges along u (at v = 0, 1) and along v
    /// (at u = 0, 1) in the plane normal to axis a, ordered so the right-hand normal points
    /// along +a (positive) or -a.
    static void polygon(const std::int32_t c[2][2], const EdgeList* const* alongU,
                        const EdgeList* const* alongV, bool positive,
                        std::vector<std::int32_t>& out);
    /// A general square (the quarter faces against finer neighbours).
    void squareFace(int a, std::int64_t plane, std::int64_t u0, std::int64_t v0, std::int64_t lenU,
                    std::int64_t lenV, bool positive, std::vector<std::int32_t>& out) const;

    static constexpr int uAxis[3] = {1, 2, 0}, vAxis[3] = {2, 0, 1};
    const std::vector<Leaf>& leaves_;
    const Lattice& g_;
    const LatticeMap& leafIndex_;
    const LatticeMap& pointIndex_;
    const std::vector<int>& patchOfFace_;
    const std::vector<FacePatch>& facePatches_;
    const std::vector<int>& patchOfFacePatch_;
    /// The patch of a boundary face of box face `boxFace` (axis a) with its min corner at
    /// `anchor` and edges `size` (finest lattice units): the last part of the face holding its
    /// centre, else the box face's.
    std::uint32_t boundaryPatch(int boxFace, int a, const Ijk& anchor,
                                const std::int64_t* size) const {
        for (std::size_t k = facePatches_.size(); k-- > 0;) {
            const FacePatch& fp = facePatches_[k];
            if (fp.face != boxFace) continue;
            bool inside = true;
            for (int b : {(a + 1) % 3, (a + 2) % 3}) {
                const double c =
                    g_.origin[b] + (double(anchor.v[b]) + 0.5 * double(size[b])) * g_.finestUnit(b);
                inside = inside && c >= fp.rectangle.min[b] && c <= fp.rectangle.max[b];
            }
            if (inside) return std::uint32_t(patchOfFacePatch_[k]);
        }
        return std::uint32_t(patchOfFace_[std::size_t(boxFace)]);
    }
};
void FaceBuilder::hangingPoints(const std::int64_t* p, int axis, std::int64_t len,
                                EdgeList& out) const {
    out.n = 0;
    if (len < 2) return;
    std::int64_t m[3] = {p[0], p[1], p[2]};
    m[axis] += len / 2;
    const std::uint32_t mid = pointAt(m);
    if (mid == UINT32_MAX) return;
    struct Span {
        std::int64_t from, len;
    };
    Span stack[32];
    std::int64_t offsets[31];
    int top = 0;
    offsets[out.n++] = len / 2;
    stack[top++] = {0, len / 2};
    stack[top++] = {len / 2, len / 2};
    while (top > 0) {
        const Span sp = stack[--top];
        if (sp.len < 2) continue;
        std::int64_t q[3] = {p[0], p[1], p[2]};
        q[axis] += sp.from + sp.len / 2;
        if (pointAt(q) == UINT32_MAX) continue;
        if (out.n == 31 || top + 2 > 32)
            throw Error("mesher: too many hanging points on one edge (internal error)");
        offsets[out.n++] = sp.from + sp.len / 2;
        stack[top++] = {sp.from, sp.len / 2};
        stack[top++] = {sp.from + sp.len / 2, sp.len / 2};
    }
    std::sort(offsets, offsets + out.n);
    for (int i = 0; i < out.n; ++i) {
        std::int64_t q[3] = {p[0], p[1], p[2]};
        q[axis] += offsets[i];
        out.pts[i] = std::int32_t(pointAt(q));
    }
}

void FaceBuilder::polygon(const std::int32_t c[2][2], const EdgeList* const* alongU,
                          const EdgeList* const* alongV, bool positive,
                          std::vector<std::int32_t>& out) {
    // Positive walk: (0,0) -u-> (1,0) -v-> (1,1) -u back-> (0,1) -v back-> (0,0).
    if (positive) {
        out.push_back(c[0][0]);
        for (int i = 0; i < alongU[0]->n; ++i) out.push_back(alongU[0]->pts[i]);
        out.push_back(c[1][0]);
        for (int i = 0; i < alongV[1]->n; ++i) out.push_back(alongV[1]->pts[i]);
        out.push_back(c[1][1]);
        for (int i = alongU[1]->n - 1; i >= 0; --i) out.push_back(alongU[1]->pts[i]);
        out.push_back(c[0][1]);
        for (int i = alongV[0]->n - 1; i >= 0; --i) out.push_back(alongV[0]->pts[i]);
    } else {
        out.push_back(c[0][0]);
        for (int i = 0; i < alongV[0]->n; ++i) out.push_back(alongV[0]->pts[i]);
        out.push_back(c[0][1]);
        for (int i = 0; i < alongU[1]->n; ++i) out.push_back(alongU[1]->pts[i]);
        out.push_back(c[1][1]);
        for (int i = alongV[1]->n - 1; i >= 0; --i) out.push_back(alongV[1]->pts[i]);
        out.push_back(c[1][0]);
        for (int i = alongU[0]->n - 1; i >= 0; --i) out.push_back(alongU[0]->pts[i]);
    }
}

void FaceBuilder::squareFace(int a, std::int64_t plane, std::int64_t u0, std::int64_t v0,
                             std::int64_t lenU, std::int64_t lenV, bool positive,
                             std::vector<std::int32_t>& out) const {
    const int u = uAxis[a], v = vAxis[a];
    std::int32_t c[2][2];
    EdgeList eu[2], ev[2];
    for (int du = 0; du < 2; ++du)
        for (int dv = 0; dv < 2; ++dv) {
            std::int64_t q[3];
            q[a] = plane;
            q[u] = u0 + du * lenU;
            q[v] = v0 + dv * lenV;
            c[du][dv] = std::int32_t(pointAt(q));
        }
    for (int k = 0; k < 2; ++k) {
        std::int64_t q[3];
        q[a] = plane;
        q[u] = u0;
        q[v] = v0 + k * lenV;
        hangingPoints(q, u, lenU, eu[k]);
        q[u] = u0 + k * lenU;
        q[v] = v0;
        hangingPoints(q, v, lenV, ev[k]);
    }
    const EdgeList* pu[2] = {&eu[0], &eu[1]};
    const EdgeList* pv[2] = {&ev[0], &ev[1]};
    polygon(c, pu, pv, positive, out);
}

void FaceBuilder::cellFaces(std::size_t ci, std::vector<FaceOut>& cellFaces,
                            std::vector<std::int32_t>& cellPts) const {
    const Leaf& leaf = leaves_[ci];
    const int l = leaf.level;
    const std::int64_t sz3[3] = {g_.size(0, l), g_.size(1, l), g_.size(2, l)};
    const Ijk anchor = decode(leaf.anchor);
    Ijk own;  // level-local coordinates
    for (int a = 0; a < 3; ++a)
        own.v[a] = g_.refines[std::size_t(a)] ? anchor.v[a] >> (g_.L - l) : anchor.v[a];
    // The cell's 8 corners and the hanging points of its 12 edges, shared by its faces.
    std::int32_t corner[8];
    for (int c = 0; c < 8; ++c) {
        const std::int64_t q[3] = {anchor.v[0] + ((c & 1) ? sz3[0] : 0),
                                   anchor.v[1] + ((c & 2) ? sz3[1] : 0),
                                   anchor.v[2] + ((c & 4) ? sz3[2] : 0)};
        corner[c] = std::int32_t(pointAt(q));
    }
    EdgeList edge[3][2][2];  // [axis][offset along u][offset along v] (u, v cyclic after axis)
    for (int a = 0; a < 3; ++a)
        for (int du = 0; du < 2; ++du)
            for (int dv = 0; dv < 2; ++dv) {
                std::int64_t q[3] = {anchor.v[0], anchor.v[1], anchor.v[2]};
                q[uAxis[a]] += du * sz3[uAxis[a]];
                q[vAxis[a]] += dv * sz3[vAxis[a]];
                hangingPoints(q, a, sz3[a], edge[a][du][dv]);
            }
    auto cornerOf = [&](int a, int side, int du, int dv) {
        int bits[3];
        bits[a] = side;
        bits[uAxis[a]] = du;
        bits[vAxis[a]] = dv;
        return corner[bits[0] | (bits[1] << 1) | (bits[2] << 2)];
    };
    auto ownFace = [&](int a, int side, std::vector<std::int32_t>& out) {
        const int u = uAxis[a], v = vAxis[a];
        std::int32_t c[2][2];
        for (int du = 0; du < 2; ++du)
            for (int dv = 0; dv < 2; ++dv) c[du][dv] = cornerOf(a, side, du, dv);
        // Edge along u at v-offset k, on the face plane (a-offset = side): the edge
        // along axis u is indexed [u][offset along vAxis[u]][offset along uAxis[v_of_u]].
        const EdgeList* eu[2];
        const EdgeList* ev[2];
        for (int k = 0; k < 2; ++k) {
            // The edge along axis u is indexed by its offsets along uAxis[u], vAxis[u].
            int offU[3] = {0, 0, 0};
            offU[a] = side;
            offU[v] = k;
            eu[k] = &edge[u][offU[uAxis[u]]][offU[vAxis[u]]];
            int offV[3] = {0, 0, 0};
            offV[a] = side;
            offV[u] = k;
            ev[k] = &edge[v][offV[uAxis[v]]][offV[vAxis[v]]];
        }
        polygon(c, eu, ev, side == 1, out);
    };
    auto emitOwn = [&](std::uint32_t nb, std::uint32_t patch, std::uint64_t key, int a, int side) {
        FaceOut f{std::uint32_t(ci), nb, patch, key, std::uint32_t(cellPts.size()), 0};
        ownFace(a, side, cellPts);
        f.count = std::uint32_t(cellPts.size()) - f.first;
        cellFaces.push_back(f);
    };
    for (int a = 0; a < 3; ++a) {
        const int u = uAxis[a], v = vAxis[a];
        for (int side = 0; side < 2; ++side) {
            const bool positive = side == 1;
            const std::int64_t plane = anchor.v[a] + (positive ? sz3[a] : 0);
            const std::int64_t n = own.v[a] + (positive ? 1 : -1);
            if (n < 0 || n >= g_.extent(a, l)) {
                const int boxFace = 2 * a + side;
                emitOwn(UINT32_MAX, boundaryPatch(boxFace, a, anchor, sz3),
                        encode(anchor.v[u], anchor.v[v], 0), a, side);
                continue;
            }
            Ijk nc = own;
            nc.v[a] = n;
            auto toLattice = [&](const Ijk& c, int level) {
                Ijk q;
                for (int k = 0; k < 3; ++k)
                    q.v[k] = g_.refines[std::size_t(k)] ? c.v[k] << (g_.L - level) : c.v[k];
                return q;
            };
            const Ijk nAnchor = toLattice(nc, l);
            const std::uint32_t hit = leafIndex_.find(nAnchor.v);
            if (hit != UINT32_MAX && leaves_[hit].level == l) {
                if (hit > ci) emitOwn(hit, 0, hit, a, side);
            } else if (hit != UINT32_MAX && leaves_[hit].level > l) {
                // Four finer neighbours (2:1; two on a planar mesh): the quarter faces touching ours.
                auto halfOf = [&](int k) {
                    return g_.refines[std::size_t(k)] ? sz3[k] / 2 : sz3[k];
                };
                const std::int64_t halfA = halfOf(a), halfU = halfOf(u), halfV = halfOf(v);
                for (int du = 0; du < (g_.refines[std::size_t(u)] ? 2 : 1); ++du)
                    for (int dv = 0; dv < (g_.refines[std::size_t(v)] ? 2 : 1); ++dv) {
                        std::int64_t m[3];
                        m[a] = positive ? plane : plane - halfA;
                        m[u] = anchor.v[u] + du * halfU;
                        m[v] = anchor.v[v] + dv * halfV;
                        const std::uint32_t fine = leafIndex_.find(m);
                        if (fine == UINT32_MAX)
                            throw Error("mesher: 2:1 balance violated (internal error)");
                        if (fine <= ci) continue;
                        FaceOut f{
                            std::uint32_t(ci), fine, 0, fine, std::uint32_t(cellPts.size()), 0};
                        squareFace(a, plane, m[u], m[v], halfU, halfV, positive, cellPts);
                        f.count = std::uint32_t(cellPts.size()) - f.first;
                        cellFaces.push_back(f);
                    }
            } else {
                // One coarser neighbour: the face is ours.
                std::uint32_t coarse = hit;
                if (coarse == UINT32_MAX) {
                    Ijk pc;
                    for (int k = 0; k < 3; ++k)
                        pc.v[k] =
                            g_.refines[std::size_t(k)] ? (nc.v[k] >> 1) << (g_.L - l + 1) : nc.v[k];
                    coarse = leafIndex_.find(pc.v);
                }
                if (coarse == UINT32_MAX)
                    throw Error("mesher: 2:1 balance violated (internal error)");
                if (coarse > ci) emitOwn(coarse, 0, coarse, a, side);
            }
        }
    }
}

/// Stage "faces": the faces of every leaf, in chunks of consecutive leaves (in parallel).
std::vector<Chunk> generateFaces(const FaceBuilder& faces, std::size_t nLeaves,
                                 Progress* progress) {
    const std::size_t chunkSize = 4096;
    const std::size_t nChunks = (nLeaves + chunkSize - 1) / chunkSize;
    std::vector<Chunk> chunks(nChunks);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nChunks, 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        std::vector<std::pair<std::uint64_t, std::size_t>> order;
        std::vector<FaceOut> cellFaces;
        std::vector<std::int32_t> cellPts;
        for (std::size_t ch = r.begin(); ch != r.end(); ++ch) {
            Chunk& chunk = chunks[ch];
            const std::size_t first = ch * chunkSize, last = std::min(nLeaves, first + chunkSize);
            chunk.faces.reserve((last - first) * 4);
            chunk.pts.reserve((last - first) * 16);
            for (std::size_t ci = first; ci < last; ++ci) {
                cellFaces.clear();
                cellPts.clear();
                faces.cellFaces(ci, cellFaces, cellPts);
                // Internal faces sorted by neighbour (upper-triangular order), then boundary faces.
                order.clear();
                for (std::size_t k = 0; k < cellFaces.size(); ++k)
                    order.push_back(
                        {cellFaces[k].neighbour == UINT32_MAX ? ~0ull : cellFaces[k].sortKey, k});
                std::sort(order.begin(), order.end());
                for (const auto& [key, k] : order) {
                    FaceOut f = cellFaces[k];
                    const std::uint32_t start = std::uint32_t(chunk.pts.size());
                    chunk.pts.insert(chunk.pts.end(), cellPts.begin() + f.first,
                                     cellPts.begin() + f.first + f.count);
                    f.first = start;
                    chunk.faces.push_back(f);
                    if (f.neighbour != UINT32_MAX) {
                        ++chunk.internal;
                        chunk.internalPts += f.count;
                    }
                }
            }
            progress::checkCancelled(progress);
        }
    });
    return chunks;
}

/// Stage "assemble": internal faces (chunks in order keep the owner order), then each patch
/// (cyclic halves in the order of their position on the face, so they match one to one); the
/// copies run in parallel into preallocated arrays.
void assembleFaces(std::vector<Chunk>& chunks, std::vector<BoundaryPatch> patches,
                   std::size_t nLeaves, VolumeMesh& mesh) {
    const std::size_t nChunks = chunks.size(), nPatches = patches.size();
    mesh.cellCount = std::int32_t(nLeaves);
    std::vector<std::vector<std::pair<std::uint64_t, std::uint64_t>>> patchFaces(
        nPatches);  // (sort key, chunk<<32 | index)
    std::size_t nInternal = 0, nInternalPts = 0, nFaces = 0, nPts = 0;
    std::vector<std::size_t> faceStart(nChunks + 1, 0), ptStart(nChunks + 1, 0);
    for (std::size_t ch = 0; ch < nChunks; ++ch) {
        const Chunk& c = chunks[ch];
        faceStart[ch] = nInternal;
        ptStart[ch] = nInternalPts;
        nInternal += c.internal;
        nInternalPts += c.internalPts;
        nFaces += c.faces.size();
        nPts += c.pts.size();
        for (std::size_t k = 0; k < c.faces.size(); ++k) {
            const FaceOut& f = c.faces[k];
            if (f.neighbour != UINT32_MAX) continue;
            const bool cyclic = patches[f.patch].type == "cyclic";
            patchFaces[f.patch].push_back({cyclic ? f.sortKey : 0, (std::uint64_t(ch) << 32) | k});
        }
    }
    mesh.faceOffsets.resize(nFaces + 1);
    mesh.facePoints.resize(nPts);
    mesh.owner.resize(nFaces);
    mesh.neighbour.resize(nInternal);
    mesh.faceOffsets[0] = 0;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nChunks, 4), [&](const auto& r) {
        for (std::size_t ch = r.begin(); ch != r.end(); ++ch) {
            const Chunk& c = chunks[ch];
            std::size_t f = faceStart[ch], p = ptStart[ch];
            for (const FaceOut& face : c.faces) {
                if (face.neighbour == UINT32_MAX) continue;
                std::copy(c.pts.begin() + face.first, c.pts.begin() + face.first + face.count,
                          mesh.facePoints.begin() + std::ptrdiff_t(p));
                p += face.count;
                mesh.owner[f] = std::int32_t(face.owner);
                mesh.neighbour[f] = std::int32_t(face.neighbour);
                mesh.faceOffsets[f + 1] = std::int64_t(p);
                ++f;
            }
        }
    });
    std::size_t f = nInternal, p = nInternalPts;
    for (std::size_t pi = 0; pi < nPatches; ++pi) {
        auto& list = patchFaces[pi];
        // Cyclic halves in the order of their position on the face, so they match one to one;
        // the others in owner order (stable).
        std::stable_sort(list.begin(), list.end(),
                         [](const auto& x, const auto& y) { return x.first < y.first; });
        patches[pi].start = std::int64_t(f);
        for (const auto& [key, ref] : list) {
            const Chunk& c = chunks[std::size_t(ref >> 32)];
            const FaceOut& face = c.faces[std::size_t(ref & 0xffffffffu)];
            std::copy(c.pts.begin() + face.first, c.pts.begin() + face.first + face.count,
                      mesh.facePoints.begin() + std::ptrdiff_t(p));
            p += face.count;
            mesh.owner[f] = std::int32_t(face.owner);
            mesh.faceOffsets[f + 1] = std::int64_t(p);
            ++f;
        }
        patches[pi].size = std::int64_t(f) - patches[pi].start;
    }
    mesh.patches = patches;
    chunks.clear();
    chunks.shrink_to_fit();
}

/// Stage "classify": per leaf its level, centre (into `centres`), signed distance, solid and
/// cut flags.
void classifyCells(const LevelSet& geometry, const MesherSettings& s, const Lattice& g,
                   const std::vector<Leaf>& leaves, const std::vector<Keys>& cutKeys,
                   OctreeMesh& result, std::vector<Vec3>& centres) {
    const int L = g.L;
    const std::size_t nLeaves = leaves.size();
    centres.resize(nLeaves);
    result.level.resize(nLeaves);
    for (std::size_t i = 0; i < nLeaves; ++i) {
        const Ijk a = decode(leaves[i].anchor);
        const int l = leaves[i].level;
        centres[i] = g.latticePoint(0, 0, 0) +
                     Vec3{(double(a.v[0]) + 0.5 * double(g.size(0, l))) * g.finestUnit(0),
                          (double(a.v[1]) + 0.5 * double(g.size(1, l))) * g.finestUnit(1),
                          (double(a.v[2]) + 0.5 * double(g.size(2, l))) * g.finestUnit(2)};
        result.level[i] = std::uint8_t(l);
    }
    result.distance = sampleDistance(geometry, centres, g, s.domain);
    result.solid.resize(nLeaves);
    result.cut.resize(nLeaves);
    const double band = geometry.halfWidth();
    for (std::size_t i = 0; i < nLeaves; ++i) {
        const int l = leaves[i].level;
        const Vec3 h = g.cellSize(l);
        const double halfDiagonal = 0.5 * length(h);
        const float d = result.distance[i];
        result.solid[i] = d < 0;
        const bool near = halfDiagonal < band && std::fabs(d) <= halfDiagonal;
        result.cut[i] =
            near || contains(cutKeys[std::size_t(l)], leaves[i].anchor >> (3 * (L - l)));
    }
}

/// Stage "fluid_region": the fluid cells connected to the seed (or, without one, to the open
/// boundaries); the other fluid pockets are recorded as voids.
/// @return per cell: 1 to keep (solid or connected fluid)
/// @throws ConfigError when the seed lies in the solid
std::vector<char> connectedFluid(const MesherSettings& s, const Lattice& g,
                                 const std::vector<Leaf>& leaves,
                                 const std::vector<int>& patchOfFace,
                                 const std::vector<Vec3>& centres, OctreeMesh& result) {
    const int L = g.L;
    const std::size_t nLeaves = leaves.size();
    const VolumeMesh& mesh = result.mesh;
    DisjointSets sets(nLeaves);
    for (std::int64_t f = 0; f < mesh.internalFaceCount(); ++f) {
        const std::int32_t o = mesh.owner[std::size_t(f)], n = mesh.neighbour[std::size_t(f)];
        if (!result.solid[std::size_t(o)] && !result.solid[std::size_t(n)]) sets.unite(o, n);
    }
    for (const auto& pair : s.periodic) {
        const BoundaryPatch& a = mesh.patches[std::size_t(patchOfFace[std::size_t(pair[0])])];
        const BoundaryPatch& b = mesh.patches[std::size_t(patchOfFace[std::size_t(pair[1])])];
        if (a.size != b.size) throw Error("mesher: periodic faces do not match (internal error)");
        for (std::int64_t k = 0; k < a.size; ++k) {
            const std::int32_t o = mesh.owner[std::size_t(a.start + k)],
                               n = mesh.owner[std::size_t(b.start + k)];
            if (!result.solid[std::size_t(o)] && !result.solid[std::size_t(n)]) sets.unite(o, n);
        }
    }
    std::vector<char> mainRoot(nLeaves, 0);
    if (s.seed) {
        std::int64_t q[3];
        for (int a = 0; a < 3; ++a)
            q[a] = std::min<std::int64_t>(
                g.extent(a, L) - 1,
                std::int64_t(std::floor(((*s.seed)[a] - g.origin[a]) / g.finestUnit(a))));
        const std::uint64_t code = encode(q[0], q[1], q[2]);
        auto it = std::upper_bound(leaves.begin(), leaves.end(), code,
                                   [](std::uint64_t c, const Leaf& lf) { return c < lf.anchor; });
        const std::size_t seedCell = std::size_t(it - leaves.begin()) - 1;
        if (result.solid[seedCell])
            throw ConfigError("domain.seed", "domain.seed (" + std::to_string((*s.seed).x) + ", " +
                                                 std::to_string((*s.seed).y) + ", " +
                                                 std::to_string((*s.seed).z) +
                                                 ") lies inside the solid");
        mainRoot[std::size_t(sets.find(std::int32_t(seedCell)))] = 1;
    } else {
        for (const BoundaryPatch& p : mesh.patches) {
            if (p.type == "wall") continue;
            for (std::int64_t f = p.start; f < p.start + p.size; ++f) {
                const std::int32_t o = mesh.owner[std::size_t(f)];
                if (!result.solid[std::size_t(o)]) mainRoot[std::size_t(sets.find(o))] = 1;
            }
        }
    }
    std::vector<char> keep(nLeaves, 1);
    std::unordered_map<std::int32_t, std::size_t> voidIndex;
    for (std::size_t c = 0; c < nLeaves; ++c) {
        if (result.solid[c]) continue;
        const std::int32_t root = sets.find(std::int32_t(c));
        if (mainRoot[std::size_t(root)]) continue;
        keep[c] = 0;
        auto [it, inserted] = voidIndex.try_emplace(root, result.voids.size());
        if (inserted) result.voids.push_back({0, 0.0, centres[c]});
        VoidRegion& v = result.voids[it->second];
        ++v.cells;
        const Vec3 h = g.cellSize(leaves[c].level);
        v.volume += h.x * h.y * h.z;
    }
    return keep;
}

/// Stage "remove_voids": the void cells left out (their faces against the solid become patch
/// "void"), with the per-cell data.
void removeVoids(const std::vector<char>& keep, OctreeMesh& result) {
    std::vector<std::int32_t> map;
    VolumeMesh kept = extractCells(result.mesh, keep, "void", "wall", &map);
    auto pick = [&](auto& v) {
        auto copy = v;
        v.resize(map.size());
        for (std::size_t i = 0; i < map.size(); ++i) v[i] = copy[std::size_t(map[i])];
    };
    pick(result.level);
    pick(result.solid);
    pick(result.cut);
    pick(result.distance);
    result.mesh = std::move(kept);
}

/// The fluid and solid zones and the counts of the finished mesh.
void finishMesh(OctreeMesh& result, int L) {
    CellZone fluidZone{"fluid", {}}, solidZone{"solid", {}};
    for (std::int32_t c = 0; c < result.mesh.cellCount; ++c)
        (result.solid[std::size_t(c)] ? solidZone : fluidZone).cells.push_back(c);
    result.mesh.cellZones = {fluidZone, solidZone};
    for (std::size_t c = 0; c < result.solid.size(); ++c) {
        (result.solid[c] ? result.solidCells : result.fluidCells)++;
        result.cutCells += result.cut[c];
    }
    result.cellsPerLevel.assign(std::size_t(L) + 1, 0);
    for (std::uint8_t l : result.level) ++result.cellsPerLevel[l];
}

}  // namespace

OctreeMesh buildOctreeMesh(const LevelSet& geometry, const MesherSettings& s, Progress* progress) {
    s.validate();
    const bool threaded = s.threaded;
    OctreeMesh result;
    auto stageStart = Clock::now();
    auto endStage = [&](const char* name) {
        const auto now = Clock::now();
        result.seconds[name] += std::chrono::duration<double>(now - stageStart).count();
        stageStart = now;
    };
    const double budget = budgetOf(s);
    result.memoryEstimateBytes = estimateMeshMemory(geometry, s);
    if (double(result.memoryEstimateBytes) > budget)
        throw BudgetError("mesh needs about " + mib(double(result.memoryEstimateBytes)) +
                          " (estimate), more than the budget of " + mib(budget) +
                          "; use fewer cells, levels or buffer layers");
    const Lattice g = latticeOf(s);

    progress::stage(progress, "octree: surface cells");
    const std::vector<Keys> cutKeys = surfaceCells(geometry, s, g, threaded);
    endStage("surface_marks");
    progress::stage(progress, "octree: refine");
    Refinement tree = refineTopDown(cutKeys, s, g, budget, threaded, progress);
    endStage("refine");
    progress::stage(progress, "octree: 2:1 balance");
    balanceTwoToOne(tree, g, s.planarAxis >= 0, threaded);
    endStage("balance");
    const std::vector<Leaf> leaves =
        leavesOf(std::move(tree), g, budget, result.cellsPerLevel, threaded);
    const std::size_t nLeaves = leaves.size();
    result.memoryEstimateBytes = std::uint64_t(double(nLeaves) * kBytesPerCell);
    endStage("leaves");

    progress::stage(progress, "mesh: points");
    const PointLattice lattice = pointLattice(g, nLeaves, budget);
    const LatticeMap leafIndex = indexLeaves(leaves, lattice);
    const LatticeMap pointIndex = numberPoints(leaves, g, lattice, result.mesh.points);
    endStage("points");

    progress::stage(progress, "mesh: faces");
    std::vector<int> patchOfFace, patchOfFacePatch;
    std::vector<BoundaryPatch> patches = boxPatches(s, patchOfFace, patchOfFacePatch);
    std::vector<Chunk> chunks = generateFaces(
        FaceBuilder(leaves, g, leafIndex, pointIndex, patchOfFace, s.facePatches, patchOfFacePatch),
        nLeaves, progress);
    endStage("faces");
    progress::stage(progress, "mesh: assemble");
    assembleFaces(chunks, std::move(patches), nLeaves, result.mesh);
    chunks.clear();
    chunks.shrink_to_fit();
    endStage("assemble");

    progress::stage(progress, "classify cells");
    std::vector<Vec3> centres;
    classifyCells(geometry, s, g, leaves, cutKeys, result, centres);
    endStage("classify");
    progress::stage(progress, "fluid region");
    const std::vector<char> keep = connectedFluid(s, g, leaves, patchOfFace, centres, result);
    endStage("fluid_region");
    if (!result.voids.empty()) {
        progress::stage(progress, "remove voids");
        removeVoids(keep, result);
        endStage("remove_voids");
    }
    finishMesh(result, g.L);
    return result;
}

VolumeMesh fluidRegion(const OctreeMesh& m, std::vector<CellField>* fields) {
    std::vector<char> keep(m.solid.size());
    for (std::size_t c = 0; c < keep.size(); ++c) keep[c] = !m.solid[c];
    // A cyclic face whose partner belongs to the solid is a wall of the fluid region.
    std::vector<char> toCut(std::size_t(m.mesh.faceCount()), 0);
    for (const BoundaryPatch& p : m.mesh.patches) {
        if (p.type != "cyclic") continue;
        const int other = m.mesh.findPatch(p.neighbourPatch);
        if (other < 0 || m.mesh.patches[std::size_t(other)].size != p.size) continue;
        const BoundaryPatch& q = m.mesh.patches[std::size_t(other)];
        for (std::int64_t k = 0; k < p.size; ++k)
            if (m.solid[std::size_t(m.mesh.owner[std::size_t(q.start + k)])])
                toCut[std::size_t(p.start + k)] = 1;
    }
    std::vector<std::int32_t> map;
    VolumeMesh fluid = extractCells(m.mesh, keep, "wall", "wall", &map, &toCut);
    if (fields) *fields = restrictFields(m.cellFields(), map);
    return fluid;
}

}  // namespace flowsculpt
