// VTK XML PolyData writer: the same raw appended layout as the .vtu writer (UInt64 headers),
// Polys only.
#include "engine/io/PolyDataIO.h"

#include "engine/core/AtomicFile.h"
#include "engine/core/Error.h"
#include "engine/io/VtkXml.h"

namespace flowsculpt {

namespace {

struct Block {
    std::string type, name;
    int components = 1;
    std::string bytes;
    std::size_t tuples = 0;  ///< FieldData arrays say how many
};

using vtkxml::asBytes;
using vtkxml::xmlEscape;

}  // namespace

void writeVtp(const std::string& path, const PolygonSet& polygons,
              const std::vector<CellField>& cellFields,
              const std::vector<IntegerCellField>& integerFields,
              const std::vector<StringField>& fieldData) {
    const std::size_t n = polygons.size();
    if (polygons.offsets.empty() ||
        polygons.offsets.back() != std::int64_t(polygons.connectivity.size()))
        throw Error(path + ": polygon offsets do not match the connectivity");
    std::vector<double> pts(polygons.points.size() * 3);
    for (std::size_t i = 0; i < polygons.points.size(); ++i) {
        pts[3 * i] = polygons.points[i].x;
        pts[3 * i + 1] = polygons.points[i].y;
        pts[3 * i + 2] = polygons.points[i].z;
    }
    // VTK's offsets are the ends of the polygons.
    const std::vector<std::int64_t> ends(polygons.offsets.begin() + 1, polygons.offsets.end());

    std::vector<Block> fieldBlocks, cellBlocks;
    for (const StringField& f : fieldData) {
        std::string bytes;
        for (const std::string& v : f.values) bytes += v + '\0';  // VTK: null-terminated strings
        fieldBlocks.push_back({"String", f.name, 1, bytes, f.values.size()});
    }
    for (const CellField& f : cellFields) {
        if (f.values.size() != n * std::size_t(f.components))
            throw Error(path + ": cell field '" + f.name + "' has " +
                        std::to_string(f.values.size()) + " values for " + std::to_string(n) +
                        " polygons");
        cellBlocks.push_back({"Float64", f.name, f.components, asBytes(f.values), 0});
    }
    for (const IntegerCellField& f : integerFields) {
        if (f.values.size() != n)
            throw Error(path + ": cell field '" + f.name + "' has " +
                        std::to_string(f.values.size()) + " values for " + std::to_string(n) +
                        " polygons");
        cellBlocks.push_back({"Int32", f.name, 1, asBytes(f.values), 0});
    }
    const Block points{"Float64", "Points", 3, asBytes(pts), 0};
    const Block connectivity{"Int32", "connectivity", 1, asBytes(polygons.connectivity), 0};
    const Block offsets{"Int64", "offsets", 1, asBytes(ends), 0};

    std::string xml;
    std::vector<const Block*> order;  // appended data in document order
    std::uint64_t offset = 0;
    auto array = [&](const Block& b, const char* indent, bool field) {
        xml += std::string(indent) + "<DataArray type=\"" + b.type + "\" Name=\"" +
               xmlEscape(b.name) + "\"";
        if (b.components != 1)
            xml += " NumberOfComponents=\"" + std::to_string(b.components) + "\"";
        if (field) xml += " NumberOfTuples=\"" + std::to_string(b.tuples) + "\"";
        xml += " format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
        offset += 8 + b.bytes.size();
        order.push_back(&b);
    };
    xml += "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
           "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n";
    if (!fieldBlocks.empty()) {
        xml += "    <FieldData>\n";
        for (const Block& b : fieldBlocks) array(b, "      ", true);
        xml += "    </FieldData>\n";
    }
    xml += "    <Piece NumberOfPoints=\"" + std::to_string(polygons.points.size()) +
           "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" +
           std::to_string(n) + "\">\n";
    if (!cellBlocks.empty()) {
        xml += "      <CellData>\n";
        for (const Block& b : cellBlocks) array(b, "        ", false);
        xml += "      </CellData>\n";
    }
    xml += "      <Points>\n";
    array(points, "        ", false);
    xml += "      </Points>\n      <Polys>\n";
    array(connectivity, "        ", false);
    array(offsets, "        ", false);
    xml += "      </Polys>\n    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";
    writeFileAtomically(path, [&](std::ostream& out) {
        out.write(xml.data(), std::streamsize(xml.size()));
        for (const Block* b : order) {
            const std::uint64_t bytes = b->bytes.size();
            out.write(reinterpret_cast<const char*>(&bytes), 8);
            out.write(b->bytes.data(), std::streamsize(bytes));
        }
        out << "\n  </AppendedData>\n</VTKFile>\n";
    });
}

}  // namespace flowsculpt
