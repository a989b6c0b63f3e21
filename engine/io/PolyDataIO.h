// FlowSculpt — VTK XML PolyData (.vtp) of polygons with cell data: the walls' shear and y+.
#pragma once

#include "engine/mesh/VolumeMesh.h"

#include <cstdint>
#include <string>
#include <vector>

namespace flowsculpt {

/// Polygons as CSR: polygon i has points connectivity[offsets[i] .. offsets[i+1]).
struct PolygonSet {
    std::vector<Vec3> points;
    std::vector<std::int64_t> offsets{0};
    std::vector<std::int32_t> connectivity;
    std::size_t size() const { return offsets.size() - 1; }
};

/// An integer per polygon (a patch index ...).
struct IntegerCellField {
    std::string name;
    std::vector<std::int32_t> values;
};

/// Strings in the file's FieldData (VTK string array), e.g. the names a patch index refers to.
struct StringField {
    std::string name;
    std::vector<std::string> values;
};

/// Writes polygons with their cell data, raw appended binary, through a temporary file.
/// @throws Error naming the file when a field's size does not match the polygons
void writeVtp(const std::string& path, const PolygonSet& polygons,
              const std::vector<CellField>& cellFields,
              const std::vector<IntegerCellField>& integerFields = {},
              const std::vector<StringField>& fieldData = {});

}  // namespace flowsculpt
