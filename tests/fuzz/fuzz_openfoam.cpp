// Fuzz target: OpenFOAM polyMesh folders. The input holds the polyMesh files one after another,
// each starting on a line "//@ NAME" (points, faces, owner, neighbour, boundary, cellZones), so that
// mutations reach every file and their cross-checks (counts, indices, patch ranges).
#include "FuzzInput.h"
#include "engine/io/MeshIO.h"

#include <cstdio>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string text(reinterpret_cast<const char*>(data), size);
    const std::string dir = fuzz::scratchDir() + "/polyMesh";
    static const bool made = std::system(("mkdir -p '" + dir + "'").c_str()) == 0;
    if (!made) std::abort();
    for (const char* name : {"points", "faces", "owner", "neighbour", "boundary", "cellZones"})
        std::remove((dir + "/" + name).c_str());
    std::size_t at = text.find("//@ ");
    while (at != std::string::npos) {
        const std::size_t eol = text.find('\n', at);
        if (eol == std::string::npos) break;
        const std::string name = text.substr(at + 4, eol - at - 4);
        const std::size_t next = text.find("//@ ", eol);
        const std::string body =
            text.substr(eol + 1, (next == std::string::npos ? text.size() : next) - eol - 1);
        if (name == "points" || name == "faces" || name == "owner" || name == "neighbour" ||
            name == "boundary" || name == "cellZones")
            fuzz::writeInput(reinterpret_cast<const std::uint8_t*>(body.data()), body.size(),
                             "polyMesh/" + name);
        at = next;
    }
    fuzz::expectCleanRefusal([&] { readOpenFoam(dir); });
    return 0;
}
