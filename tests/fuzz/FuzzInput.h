// FlowSculpt — what every libFuzzer target shares: the input as a file (most readers take a
// path, as the application gives them one) and the rule that decides a finding.
//
// A reader may refuse any input, but only with our own error (flowsculpt::Error: InputError or
// ConfigError, naming the file and place). Any other exception escapes the target and libFuzzer
// reports it as a crash, as it does a sanitizer report, a hang (-timeout) or an allocation past
// -malloc_limit_mb (a count read from the file and believed).
#pragma once

#include "engine/core/Error.h"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <unistd.h>

namespace flowsculpt::fuzz {

/// A scratch folder of this process (libFuzzer's workers are processes, so no two share one).
inline const std::string& scratchDir() {
    static const std::string dir = [] {
        const char* base = std::getenv("TMPDIR");
        std::string d = std::string(base && *base ? base : "/tmp") + "/flowsculpt-fuzz-" +
                        std::to_string(::getpid());
        std::string mk = "mkdir -p '" + d + "'";
        if (std::system(mk.c_str()) != 0) std::abort();
        return d;
    }();
    return dir;
}

/// Writes the input to `name` in the scratch folder and returns the path.
inline std::string writeInput(const std::uint8_t* data, std::size_t size, const std::string& name) {
    const std::string path = scratchDir() + "/" + name;
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
    if (!out) std::abort();
    return path;
}

/// Runs `read`; our own refusal is a clean outcome, anything else escapes.
template <typename Read>
void expectCleanRefusal(Read&& read) {
    try {
        read();
    } catch (const flowsculpt::Error&) {}
}

}  // namespace flowsculpt::fuzz
