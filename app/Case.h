// FlowSculpt — the case file (TOML): geometry, tools, domain and meshing; the flow and
// solver sections are added by the solver. Every error names the file, key and line.
#pragma once

#include "engine/OctreeMesher.h"
#include "engine/Tool.h"

#include <cstdint>
#include <string>
#include <vector>

namespace flowsculpt {
class Document;
class Progress;
}

namespace flowsculpt::app {

struct CaseFile {
    std::string path;       ///< the case file
    std::string directory;  ///< relative paths are relative to this
    std::string surface;    ///< resolved path of [geometry] surface
    std::string toolsFile;  ///< resolved path of [geometry] tools (legacy file), may be empty
    std::vector<Tool> tools;  ///< tools file first, then the case's [[tool]] tables
    double voxel = 0;         ///< 0: the finest cell's smallest edge
    MesherSettings mesher;
    std::int64_t seedLine = 0;  ///< for errors about the seed
    bool hasDomain = false;
};

/// Reads and checks a case file.
/// @throws InputError naming the file, line and key for bad keys, types or values
CaseFile readCase(const std::string& path);

/// The voxel size the case implies: `voxel` if given, else the finest cell's smallest edge.
double caseVoxel(const CaseFile& c);

/// Loads the surface, applies the tools: the case's geometry.
void buildGeometry(const CaseFile& c, Document& doc, Progress* progress);

}  // namespace flowsculpt::app
