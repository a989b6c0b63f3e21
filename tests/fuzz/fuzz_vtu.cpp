// Fuzz target: VTU volume meshes (VTK XML; inline ASCII/base64 and raw appended data).
#include "FuzzInput.h"
#include "engine/io/MeshIO.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string path = fuzz::writeInput(data, size, "mesh.vtu");
    std::vector<CellField> fields;
    fuzz::expectCleanRefusal([&] { readVtu(path, &fields); });
    return 0;
}
