// Fuzz target: surface files (STL ASCII and binary, OBJ, gzip-compressed: content decides).
#include "FuzzInput.h"
#include "engine/io/SurfaceIO.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string path = fuzz::writeInput(data, size, "surface.stl");
    fuzz::expectCleanRefusal([&] { readSurface(path); });
    return 0;
}
