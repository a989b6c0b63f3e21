#include "morph/Layers.h"

#include "engine/AtomicFile.h"
#include "engine/Error.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace flowsculpt::morph {

std::vector<std::int64_t> LayerFlags::countPerLevel() const {
    std::vector<std::int64_t> n(std::size_t(std::max(levels, 1)), 0);
    for (std::int32_t l : level)
        if (l > 0) {
            if (std::size_t(l) > n.size()) n.resize(std::size_t(l), 0);
            ++n[std::size_t(l - 1)];
        }
    return n;
}

std::uint64_t meshHash(const VolumeMesh& mesh) {
    std::uint64_t h = 1469598103934665603ull;
    auto mix = [&](const void* data, std::size_t bytes) {
        const unsigned char* p = static_cast<const unsigned char*>(data);
        for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
    };
    mix(mesh.points.data(), mesh.points.size() * sizeof(Vec3));
    mix(mesh.faceOffsets.data(), mesh.faceOffsets.size() * sizeof(std::int64_t));
    mix(mesh.facePoints.data(), mesh.facePoints.size() * sizeof(std::int32_t));
    mix(mesh.owner.data(), mesh.owner.size() * sizeof(std::int32_t));
    mix(mesh.neighbour.data(), mesh.neighbour.size() * sizeof(std::int32_t));
    return h;
}

LayerFlags flagLayers(const VolumeMesh& mesh, const CellShapes& shapes, const std::vector<std::string>& walls, int levels) {
    LayerFlags flags;
    flags.walls = walls;
    flags.levels = std::max(levels, 1);
    flags.meshHash = meshHash(mesh);
    const std::size_t nn = mesh.points.size();
    flags.root.assign(nn, -1);
    flags.level.assign(nn, 0);
    std::vector<char> onWall(nn, 0);
    for (const std::string& w : walls) {
        const int p = mesh.findPatch(w);
        if (p < 0) {
            std::string names;
            for (const auto& q : mesh.patches) names += (names.empty() ? "" : ", ") + q.name;
            throw ConfigError("walls: the mesh has no patch '" + w + "' (patches: " + names + ")");
        }
        const BoundaryPatch& patch = mesh.patches[std::size_t(p)];
        for (std::int64_t f = patch.start; f < patch.start + patch.size; ++f)
            for (int k = 0; k < mesh.facePointCount(f); ++k) onWall[std::size_t(mesh.face(f)[k])] = 1;
    }
    std::vector<std::int32_t> roots;
    for (std::size_t i = 0; i < nn; ++i)
        if (onWall[i]) {
            flags.root[i] = std::int32_t(i);
            flags.level[i] = 1;
            roots.push_back(std::int32_t(i));
        }
    auto layered = [&](std::int32_t c) {
        const CellKind k = shapes.kind[std::size_t(c)];
        return k == CellKind::Hex || k == CellKind::Prism;
    };
    auto holds = [&](std::int32_t c, std::int32_t node) {
        const std::int32_t* p = shapes.cellNodes(c);
        return std::find(p, p + shapes.nodeCount(c), node) != p + shapes.nodeCount(c);
    };
    std::vector<std::int32_t> above, chain;
    std::vector<std::pair<std::int32_t, int>> counts;
    for (std::int32_t r : roots) {
        std::int32_t prev = -1, cur = r;
        chain.assign(1, r);
        for (int level = 2; level <= flags.levels; ++level) {
            above.clear();
            for (std::int64_t k = shapes.cellOffsets[std::size_t(cur)]; k < shapes.cellOffsets[std::size_t(cur) + 1]; ++k) {
                const std::int32_t c = shapes.cellsOfNode[std::size_t(k)];
                if (!layered(c) || (prev >= 0 && holds(c, prev))) continue;
                above.push_back(c);
            }
            if (above.empty()) break;
            counts.clear();
            for (std::int32_t c : above) {
                const std::int32_t* p = shapes.cellNodes(c);
                for (const auto& e : shapeEdges(shapes.kind[std::size_t(c)])) {
                    std::int32_t other = -1;
                    if (p[e[0]] == cur) other = p[e[1]];
                    else if (p[e[1]] == cur) other = p[e[0]];
                    if (other < 0 || onWall[std::size_t(other)]) continue;
                    if (std::find(chain.begin(), chain.end(), other) != chain.end()) continue;
                    auto it = std::find_if(counts.begin(), counts.end(), [&](const auto& q) { return q.first == other; });
                    if (it == counts.end()) counts.push_back({other, 1});
                    else ++it->second;
                }
            }
            if (counts.empty()) break;
            std::sort(counts.begin(), counts.end(), [](const auto& a, const auto& b) { return a.second != b.second ? a.second > b.second : a.first < b.first; });
            // The wall-normal edge is the one held by every layer cell above (in a layer each cell
            // above holds it; past the layers, among unstructured prisms, none does); of several
            // (at the domain's edges, where the cells above are fewer) the one going on straightest.
            if (counts[0].second < int(above.size())) break;  // no edge common to all: out of the layers
            std::int32_t next = counts[0].first;
            if (counts.size() > 1 && counts[1].second == counts[0].second) {
                if (prev < 0) break;  // ambiguous at the wall itself: not a layer
                const Vec3 along = normalized(mesh.points[std::size_t(cur)] - mesh.points[std::size_t(prev)]);
                double best = -2;
                for (const auto& [node, count] : counts) {
                    if (count != counts[0].second) break;
                    const double a = dot(normalized(mesh.points[std::size_t(node)] - mesh.points[std::size_t(cur)]), along);
                    if (a > best) best = a, next = node;
                }
                if (best < 0.5) break;  // a turn of more than 60 degrees: the layers ended
            }
            // A node reached from two walls belongs to the nearer one (the lower level).
            if (flags.level[std::size_t(next)] == 0 || flags.level[std::size_t(next)] > level) {
                flags.level[std::size_t(next)] = level;
                flags.root[std::size_t(next)] = r;
            }
            chain.push_back(next);
            prev = cur;
            cur = next;
        }
    }
    return flags;
}

void writeLayerFile(const std::string& path, const LayerFlags& flags) {
    writeFileAtomically(path, [&](std::ostream& s) {
        s << "# FlowSculpt viscous-layer pointer file: node root level (0-based nodes)\n";
        char hash[32];
        std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(flags.meshHash));
        s << "hash " << hash << "\n";
        s << "walls";
        for (std::size_t i = 0; i < flags.walls.size(); ++i) s << (i ? "," : " ") << flags.walls[i];
        s << "\nlevels " << flags.levels << "\n";
        std::int64_t n = 0;
        for (std::int32_t l : flags.level) n += l > 0;
        s << "nodes " << n << " of " << flags.level.size() << "\n";
        for (std::size_t i = 0; i < flags.level.size(); ++i)
            if (flags.level[i] > 0) s << i << ' ' << flags.root[i] << ' ' << flags.level[i] << '\n';
    }, false);
}

LayerFlags readLayerFile(const std::string& path, const VolumeMesh& mesh) {
    std::ifstream in(path);
    if (!in) throw InputError(path, "", "cannot open the layer pointer file (run 'flowsculpt morph flag' first)");
    LayerFlags flags;
    std::string line, word;
    int lineNo = 0;
    auto fail = [&](const std::string& what) -> void { throw InputError(path, "line " + std::to_string(lineNo), what); };
    auto next = [&]() {
        do {
            if (!std::getline(in, line)) {
                ++lineNo;
                fail("the file ends early (truncated?)");
            }
            ++lineNo;
        } while (!line.empty() && line[0] == '#');
        return std::istringstream(line);
    };
    {
        auto s = next();
        std::string hex;
        if (!(s >> word >> hex) || word != "hash") fail("expected 'hash HEX'");
        char* end = nullptr;
        flags.meshHash = std::strtoull(hex.c_str(), &end, 16);
        if (!end || *end) fail("bad hash '" + hex + "'");
        if (flags.meshHash != meshHash(mesh))
            fail("was written for another mesh (the mesh hash differs): flag the layers again with 'flowsculpt morph flag'");
    }
    {
        auto s = next();
        std::string names;
        if (!(s >> word) || word != "walls") fail("expected 'walls NAME,NAME'");
        s >> names;
        std::stringstream ns(names);
        for (std::string w; std::getline(ns, w, ',');)
            if (!w.empty()) flags.walls.push_back(w);
    }
    {
        auto s = next();
        if (!(s >> word >> flags.levels) || word != "levels" || flags.levels < 1 || flags.levels > 1000) fail("expected 'levels N' (1 to 1000)");
    }
    std::int64_t count = 0, total = 0;
    {
        auto s = next();
        std::string of;
        if (!(s >> word >> count >> of >> total) || word != "nodes" || of != "of") fail("expected 'nodes N of M'");
        if (total != std::int64_t(mesh.points.size())) fail("counts " + std::to_string(total) + " nodes, the mesh has " + std::to_string(mesh.points.size()));
        if (count < 0 || count > total) fail("node count " + std::to_string(count) + " is impossible");
    }
    flags.root.assign(mesh.points.size(), -1);
    flags.level.assign(mesh.points.size(), 0);
    for (std::int64_t i = 0; i < count; ++i) {
        auto s = next();
        std::int64_t node = 0, root = 0, level = 0;
        if (!(s >> node >> root >> level)) fail("expected 'node root level'");
        if (node < 0 || node >= total || root < 0 || root >= total) fail("node index out of range");
        if (level < 1 || level > flags.levels) fail("level " + std::to_string(level) + " outside 1.." + std::to_string(flags.levels));
        flags.root[std::size_t(node)] = std::int32_t(root);
        flags.level[std::size_t(node)] = std::int32_t(level);
    }
    return flags;
}

std::string layerFileFor(const std::string& meshPath) {
    namespace fs = std::filesystem;
    fs::path p(meshPath);
    if (fs::is_directory(p)) return (p / "layers.ptr").string();
    return meshPath + ".layers";
}

}  // namespace flowsculpt::morph
