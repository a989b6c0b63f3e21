// Fuzz target: the application's GUI scripts (parsed and checked before anything runs).
#include "FuzzInput.h"
#include "app/gui/Script.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string text(reinterpret_cast<const char*>(data), size);
    fuzz::expectCleanRefusal([&] { gui::parseScript(text, "fuzz.script"); });
    return 0;
}
