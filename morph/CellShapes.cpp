#include "morph/CellShapes.h"

#include "engine/Error.h"

#include <algorithm>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace flowsculpt::morph {

const char* toString(CellKind kind) {
    switch (kind) {
    case CellKind::Tet: return "tet";
    case CellKind::Pyramid: return "pyramid";
    case CellKind::Prism: return "prism";
    case CellKind::Hex: return "hex";
    case CellKind::Polyhedron: return "polyhedron";
    }
    return "?";
}

std::array<std::int64_t, 5> CellShapes::counts() const {
    std::array<std::int64_t, 5> n{};
    for (CellKind k : kind) ++n[std::size_t(k)];
    return n;
}

CellFaces cellFaces(const VolumeMesh& mesh) {
    CellFaces cf;
    const std::size_t nc = std::size_t(mesh.cellCount);
    cf.offsets.assign(nc + 1, 0);
    for (std::int64_t f = 0; f < mesh.faceCount(); ++f) {
        ++cf.offsets[std::size_t(mesh.owner[std::size_t(f)]) + 1];
        if (f < mesh.internalFaceCount()) ++cf.offsets[std::size_t(mesh.neighbour[std::size_t(f)]) + 1];
    }
    for (std::size_t c = 0; c < nc; ++c) cf.offsets[c + 1] += cf.offsets[c];
    cf.faces.resize(std::size_t(cf.offsets[nc]));
    cf.owned.resize(cf.faces.size());
    std::vector<std::int64_t> fill(cf.offsets.begin(), cf.offsets.end() - 1);
    for (std::int64_t f = 0; f < mesh.faceCount(); ++f) {
        const std::size_t o = std::size_t(fill[std::size_t(mesh.owner[std::size_t(f)])]++);
        cf.faces[o] = f;
        cf.owned[o] = 1;
        if (f < mesh.internalFaceCount()) {
            const std::size_t n = std::size_t(fill[std::size_t(mesh.neighbour[std::size_t(f)])]++);
            cf.faces[n] = f;
            cf.owned[n] = 0;
        }
    }
    return cf;
}

const std::vector<std::array<int, 2>>& shapeEdges(CellKind kind) {
    static const std::vector<std::array<int, 2>> tet = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}};
    static const std::vector<std::array<int, 2>> pyramid = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {0, 4}, {1, 4}, {2, 4}, {3, 4}};
    static const std::vector<std::array<int, 2>> prism = {{0, 1}, {1, 2}, {2, 0}, {3, 4}, {4, 5}, {5, 3}, {0, 3}, {1, 4}, {2, 5}};
    static const std::vector<std::array<int, 2>> hex = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                                        {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
    static const std::vector<std::array<int, 2>> none;
    return perKind(kind, tet, pyramid, prism, hex, none);
}

namespace {

/// One cell's faces with outward point order, and what can be derived from them.
struct LocalCell {
    std::vector<std::vector<std::int32_t>> faces;  // outward order
    std::vector<std::int32_t> nodes;                // distinct, first seen
    std::vector<std::array<std::int32_t, 2>> edges;  // undirected, sorted pairs

    bool hasEdge(std::int32_t a, std::int32_t b) const {
        const std::array<std::int32_t, 2> e = {std::min(a, b), std::max(a, b)};
        return std::find(edges.begin(), edges.end(), e) != edges.end();
    }
    bool hasFace(const std::vector<std::int32_t>& pts) const {
        std::vector<std::int32_t> want = pts;
        std::sort(want.begin(), want.end());
        for (const auto& f : faces) {
            std::vector<std::int32_t> have = f;
            std::sort(have.begin(), have.end());
            if (have == want) return true;
        }
        return false;
    }
};

/// Bottom face (inward order) plus, for each of its nodes, the one node off the face joined to
/// it by an edge; empty when the cell does not have that structure.
bool extrude(const LocalCell& cell, const std::vector<std::int32_t>& outwardBottom, std::vector<std::int32_t>& ordered) {
    std::vector<std::int32_t> bottom(outwardBottom.rbegin(), outwardBottom.rend());
    ordered = bottom;
    for (std::int32_t b : bottom) {
        std::int32_t top = -1;
        for (std::int32_t n : cell.nodes) {
            if (std::find(bottom.begin(), bottom.end(), n) != bottom.end()) continue;
            if (!cell.hasEdge(b, n)) continue;
            if (top >= 0) return false;  // two edges off the face from one node: not a prism/hex
            top = n;
        }
        if (top < 0) return false;
        ordered.push_back(top);
    }
    std::vector<std::int32_t> topFace(ordered.begin() + std::ptrdiff_t(bottom.size()), ordered.end());
    std::vector<std::int32_t> sorted = topFace;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) return false;
    return cell.hasFace(topFace);
}

}  // namespace

CellShapes classifyCells(const VolumeMesh& mesh) {
    const CellFaces cf = cellFaces(mesh);
    CellShapes shapes;
    const std::int32_t nc = mesh.cellCount;
    // Broken input first, in a fixed order, so the error names the same place on any number of threads.
    for (std::int64_t f = 0; f < mesh.faceCount(); ++f) {
        const std::int32_t* p = mesh.face(f);
        for (int i = 0; i < mesh.facePointCount(f); ++i)
            if (p[i] < 0 || p[i] >= std::int32_t(mesh.points.size()))
                throw InputError("mesh", "face " + std::to_string(f), "refers to point " + std::to_string(p[i]) + ", which does not exist");
    }
    for (std::int32_t c = 0; c < nc; ++c) {
        const std::int64_t n = cf.offsets[std::size_t(c) + 1] - cf.offsets[std::size_t(c)];
        if (n < 4) throw InputError("mesh", "cell " + std::to_string(c), "has " + std::to_string(n) + " faces (at least 4 needed)");
    }
    shapes.kind.resize(std::size_t(nc));
    // Cells in blocks, in parallel; the blocks' node lists are joined in block order after.
    constexpr std::int32_t blockSize = 4096;
    const std::int32_t blocks = (nc + blockSize - 1) / blockSize;
    std::vector<std::vector<std::int32_t>> blockNodes(std::size_t(std::max(blocks, 0)));
    std::vector<std::int32_t> nodeCount(static_cast<std::size_t>(nc));
    auto classifyBlock = [&](std::int32_t block, LocalCell& cell) {
        std::vector<std::int32_t>& out = blockNodes[std::size_t(block)];
        for (std::int32_t c = block * blockSize; c < std::min(nc, (block + 1) * blockSize); ++c) {
            cell.faces.clear();
            cell.nodes.clear();
            cell.edges.clear();
            int tris = 0, quads = 0;
            for (std::int64_t k = cf.offsets[std::size_t(c)]; k < cf.offsets[std::size_t(c) + 1]; ++k) {
                const std::int64_t f = cf.faces[std::size_t(k)];
                const int n = mesh.facePointCount(f);
                const std::int32_t* p = mesh.face(f);
                std::vector<std::int32_t> pts(p, p + n);
                if (!cf.owned[std::size_t(k)]) std::reverse(pts.begin(), pts.end());
                for (int i = 0; i < n; ++i) {
                    const std::int32_t a = pts[std::size_t(i)], b = pts[std::size_t((i + 1) % n)];
                    const std::array<std::int32_t, 2> e = {std::min(a, b), std::max(a, b)};
                    if (std::find(cell.edges.begin(), cell.edges.end(), e) == cell.edges.end()) cell.edges.push_back(e);
                    if (std::find(cell.nodes.begin(), cell.nodes.end(), a) == cell.nodes.end()) cell.nodes.push_back(a);
                }
                tris += n == 3;
                quads += n == 4;
                cell.faces.push_back(std::move(pts));
            }
            const std::size_t nf = cell.faces.size(), nn = cell.nodes.size();
            CellKind kind = CellKind::Polyhedron;
            std::vector<std::int32_t> ordered;
            auto firstFaceWith = [&](std::size_t points) -> const std::vector<std::int32_t>* {
                for (const auto& f : cell.faces)
                    if (f.size() == points) return &f;
                return nullptr;
            };
            if (nf == 6 && quads == 6 && nn == 8) {
                if (extrude(cell, *firstFaceWith(4), ordered)) kind = CellKind::Hex;
            } else if (nf == 5 && tris == 2 && quads == 3 && nn == 6) {
                if (extrude(cell, *firstFaceWith(3), ordered)) kind = CellKind::Prism;
            } else if (nf == 5 && tris == 4 && quads == 1 && nn == 5) {
                const auto& base = *firstFaceWith(4);
                ordered.assign(base.rbegin(), base.rend());
                for (std::int32_t n : cell.nodes)
                    if (std::find(base.begin(), base.end(), n) == base.end()) ordered.push_back(n);
                kind = CellKind::Pyramid;
            } else if (nf == 4 && tris == 4 && nn == 4) {
                const auto& base = cell.faces[0];
                ordered.assign(base.rbegin(), base.rend());
                for (std::int32_t n : cell.nodes)
                    if (std::find(base.begin(), base.end(), n) == base.end()) ordered.push_back(n);
                kind = CellKind::Tet;
            }
            if (kind == CellKind::Polyhedron) ordered = cell.nodes;
            shapes.kind[std::size_t(c)] = kind;
            out.insert(out.end(), ordered.begin(), ordered.end());
            nodeCount[std::size_t(c)] = std::int32_t(ordered.size());
        }
    };
    tbb::parallel_for(tbb::blocked_range<std::int32_t>(0, blocks, 1), [&](const tbb::blocked_range<std::int32_t>& range) {
        LocalCell cell;
        for (std::int32_t block = range.begin(); block < range.end(); ++block) classifyBlock(block, cell);
    });
    shapes.nodeOffsets.assign(std::size_t(nc) + 1, 0);
    for (std::int32_t c = 0; c < nc; ++c) shapes.nodeOffsets[std::size_t(c) + 1] = shapes.nodeOffsets[std::size_t(c)] + nodeCount[std::size_t(c)];
    shapes.nodes.reserve(std::size_t(shapes.nodeOffsets.back()));
    for (const auto& out : blockNodes) shapes.nodes.insert(shapes.nodes.end(), out.begin(), out.end());
    // Node -> cells.
    shapes.cellOffsets.assign(mesh.points.size() + 1, 0);
    for (std::int32_t n : shapes.nodes) ++shapes.cellOffsets[std::size_t(n) + 1];
    for (std::size_t i = 0; i < mesh.points.size(); ++i) shapes.cellOffsets[i + 1] += shapes.cellOffsets[i];
    shapes.cellsOfNode.resize(shapes.nodes.size());
    std::vector<std::int64_t> fill(shapes.cellOffsets.begin(), shapes.cellOffsets.end() - 1);
    for (std::int32_t c = 0; c < nc; ++c)
        for (int k = 0; k < shapes.nodeCount(c); ++k) shapes.cellsOfNode[std::size_t(fill[std::size_t(shapes.cellNodes(c)[k])]++)] = c;
    return shapes;
}

}  // namespace flowsculpt::morph
