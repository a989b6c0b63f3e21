// Fuzz target: the morphing tool's layer pointer file, read against one fixed mesh (a single
// hexahedron whose six faces are the patch "wall"). The seed carries that mesh's hash, so
// mutations get past the staleness check to the node, root and level lines.
#include "FuzzInput.h"
#include "morph/Layers.h"

namespace {
flowsculpt::VolumeMesh unitHex() {
    using namespace flowsculpt;
    VolumeMesh m;
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) m.points.push_back(Vec3{double(i), double(j), double(k)});
    const std::int32_t faces[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                      {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
    for (const auto& f : faces) m.addFace(f, 4, 0);
    m.cellCount = 1;
    m.patches.push_back(BoundaryPatch{"wall", "wall", 0, 6, ""});
    return m;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    static const VolumeMesh mesh = unitHex();
    const std::string path = fuzz::writeInput(data, size, "mesh.layers");
    fuzz::expectCleanRefusal([&] { morph::readLayerFile(path, mesh); });
    return 0;
}

// FLOWSCULPT_FUZZ_LAYER_SEED=PATH writes a valid pointer file for the mesh there (the seed:
// every node a wall node of "wall"), so the corpus never holds a hash that has gone stale.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
    using namespace flowsculpt;
    if (const char* seed = std::getenv("FLOWSCULPT_FUZZ_LAYER_SEED")) {
        const VolumeMesh mesh = unitHex();
        morph::LayerFlags flags;
        flags.root = {0, 1, 2, 3, 4, 5, 6, 7};
        flags.level.assign(8, 1);
        flags.walls = {"wall"};
        flags.levels = 1;
        flags.meshHash = morph::meshHash(mesh);
        morph::writeLayerFile(seed, flags);
    }
    return 0;
}
