// Fuzz target: Fluent .msh volume meshes (ASCII and binary sections).
#include "FuzzInput.h"
#include "engine/io/MeshIO.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string path = fuzz::writeInput(data, size, "mesh.msh");
    fuzz::expectCleanRefusal([&] { readFluent(path); });
    return 0;
}
