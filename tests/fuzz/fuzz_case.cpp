// Fuzz target: case files (TOML: geometry, domain, patches, flow, solver, output).
#include "FuzzInput.h"
#include "app/Case.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string path = fuzz::writeInput(data, size, "case.toml");
    fuzz::expectCleanRefusal([&] { app::readCase(path); });
    return 0;
}
