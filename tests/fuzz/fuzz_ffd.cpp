// Fuzz target: FFD lattice files of the morphing tool (TOML).
#include "FuzzInput.h"
#include "morph/Ffd.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string text(reinterpret_cast<const char*>(data), size);
    fuzz::expectCleanRefusal([&] { morph::parseFfd(text, "fuzz.toml"); });
    return 0;
}
