// What the benchmarks against OpenFOAM share: writing a case's dictionaries, turning a slab's
// front and back into "empty" patches, and reading simpleFoam's log and fields back.
#pragma once

#include "engine/core/Vec3.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace flowsculpt::bench {

inline std::string foamHeader(const std::string& cls, const std::string& object,
                              const std::string& location = "") {
    return "FoamFile\n{\n    version 2.0;\n    format ascii;\n    class " + cls + ";\n" +
           (location.empty() ? "" : "    location \"" + location + "\";\n") + "    object " +
           object + ";\n}\n\n";
}

inline void writeText(const std::filesystem::path& p, const std::string& text) {
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p) << text;
}

inline std::string readText(const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
}

/// A one-cell-thick slab is 2-D to OpenFOAM with "empty" front and back patches, its
/// recommended treatment: the polyMesh/boundary entries of `patches` become type empty.
inline void makePatchesEmpty(const std::filesystem::path& caseDir,
                             const std::vector<std::string>& patches) {
    const std::filesystem::path boundary = caseDir / "constant" / "polyMesh" / "boundary";
    std::string b = readText(boundary);
    for (const std::string& patch : patches) {
        const std::size_t at = b.find(patch + "\n");
        if (at == std::string::npos) continue;
        const std::size_t open = b.find('{', at), close = b.find('}', at);
        if (open == std::string::npos) continue;
        const std::size_t type = b.find("type", open);
        const std::size_t end = b.find(';', type);
        if (type < close) b.replace(type, end - type, "type            empty");
        const std::size_t groups = b.find("inGroups", open);
        if (groups != std::string::npos && groups < b.find('}', open))
            b.erase(groups, b.find(';', groups) + 1 - groups);
    }
    std::ofstream(boundary) << b;
}

/// Cell values of an ASCII OpenFOAM volVectorField (internalField nonuniform List<vector>).
inline std::vector<Vec3> readFoamVectors(const std::filesystem::path& file) {
    const std::string s = readText(file);
    std::size_t at = s.find("internalField");
    if (at == std::string::npos) return {};
    at = s.find("List<vector>", at);
    if (at == std::string::npos) return {};
    char* p = const_cast<char*>(s.c_str()) + at + 12;
    const long count = std::strtol(p, &p, 10);
    std::vector<Vec3> out;
    out.reserve(std::size_t(count));
    while (*p && *p != '(') ++p;
    ++p;
    for (long i = 0; i < count; ++i) {
        while (*p && *p != '(') ++p;
        ++p;
        Vec3 v;
        v.x = std::strtod(p, &p);
        v.y = std::strtod(p, &p);
        v.z = std::strtod(p, &p);
        out.push_back(v);
    }
    return out;
}

/// Cumulative ExecutionTime (CPU seconds) per iteration from a simpleFoam log.
inline std::map<int, double> foamExecutionTimes(const std::string& log) {
    std::map<int, double> executionTime;
    std::ifstream in(log);
    int iteration = 0;
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("Time = ", 0) == 0) iteration = std::atoi(line.c_str() + 7);
        const auto at = line.find("ExecutionTime = ");
        if (at != std::string::npos) executionTime[iteration] = std::atof(line.c_str() + at + 16);
    }
    return executionTime;
}

}  // namespace flowsculpt::bench
