// Fuzz target: tool files, both kinds: the paper's text format and TOML [[tool]] tables.
#include "FuzzInput.h"
#include "engine/io/ToolFile.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string text(reinterpret_cast<const char*>(data), size);
    fuzz::expectCleanRefusal([&] { parseLegacyToolFile(text, "fuzz.cfg"); });
    fuzz::expectCleanRefusal([&] { parseTomlTools(text, "fuzz.toml"); });
    return 0;
}
