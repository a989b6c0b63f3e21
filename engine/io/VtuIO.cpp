// VTK XML unstructured grid (.vtu): polyhedron cells with raw appended binary data.
// Boundary patches and cell zones travel as FieldData arrays, so our meshes round-trip
// exactly; other VTU files are read with one "boundary" patch.
#include "engine/core/AtomicFile.h"
#include "engine/core/Error.h"
#include "engine/io/MeshIO.h"
#include "engine/io/VtkXml.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <map>
#include <unordered_map>

namespace flowsculpt {

namespace {

constexpr std::uint8_t kVtkTetra = 10, kVtkHexahedron = 12, kVtkWedge = 13, kVtkPyramid = 14,
                       kVtkPolyhedron = 42;

struct Block {
    std::string type, name;
    int components = 1;
    std::string bytes;
};

std::string fieldNames(const std::vector<std::string>& names) {
    std::string s;
    for (const auto& n : names) s += n + '\n';
    return s;
}

using vtkxml::asBytes;
using vtkxml::xmlEscape;

}  // namespace

void writeVtu(const std::string& path, const VolumeMesh& mesh,
              const std::vector<CellField>& cellFields, const std::vector<CellField>& pointFields) {
    const std::size_t nc = std::size_t(mesh.cellCount);
    // Faces of each cell as CSR (counting sort); a face is reversed (~f) where the cell is its
    // neighbour, so every cell lists its faces outward.
    std::vector<std::int64_t> cellFaceStart(nc + 1, 0);
    for (std::int64_t f = 0; f < mesh.faceCount(); ++f) {
        ++cellFaceStart[std::size_t(mesh.owner[std::size_t(f)]) + 1];
        if (f < mesh.internalFaceCount())
            ++cellFaceStart[std::size_t(mesh.neighbour[std::size_t(f)]) + 1];
    }
    for (std::size_t c = 0; c < nc; ++c) cellFaceStart[c + 1] += cellFaceStart[c];
    std::vector<std::int64_t> cellFaceList(static_cast<std::size_t>(cellFaceStart[nc]));
    {
        std::vector<std::int64_t> fill(cellFaceStart.begin(), cellFaceStart.end() - 1);
        for (std::int64_t f = 0; f < mesh.faceCount(); ++f) {
            cellFaceList[std::size_t(fill[std::size_t(mesh.owner[std::size_t(f)])]++)] = f;
            if (f < mesh.internalFaceCount())
                cellFaceList[std::size_t(fill[std::size_t(mesh.neighbour[std::size_t(f)])]++)] = ~f;
        }
    }
    std::vector<std::int32_t> connectivity, faces;
    std::vector<std::int64_t> offsets(nc), faceOffsets(nc), boundaryPatch, boundaryId;
    std::vector<std::uint8_t> types(nc, kVtkPolyhedron);
    connectivity.reserve(nc * 10);
    faces.reserve(mesh.facePoints.size() * 2 + nc * 8);
    std::vector<std::int32_t> patchOfFace(std::size_t(mesh.faceCount() - mesh.internalFaceCount()),
                                          -1);
    for (std::size_t p = 0; p < mesh.patches.size(); ++p)
        for (std::int64_t f = mesh.patches[p].start;
             f < mesh.patches[p].start + mesh.patches[p].size; ++f)
            patchOfFace[std::size_t(f - mesh.internalFaceCount())] = std::int32_t(p);
    std::vector<std::int32_t> unique;
    for (std::size_t c = 0; c < nc; ++c) {
        unique.clear();
        faces.push_back(std::int32_t(cellFaceStart[c + 1] - cellFaceStart[c]));
        for (std::int64_t k = cellFaceStart[c]; k < cellFaceStart[c + 1]; ++k) {
            const std::int64_t ref = cellFaceList[std::size_t(k)];
            const bool reversed = ref < 0;
            const std::int64_t f = reversed ? ~ref : ref;
            const int n = mesh.facePointCount(f);
            const std::int32_t* p = mesh.face(f);
            faces.push_back(n);
            for (int i = 0; i < n; ++i) {
                const std::int32_t q = p[reversed ? (n - i) % n : i];
                faces.push_back(q);
                unique.push_back(q);
            }
            if (f >= mesh.internalFaceCount()) {
                boundaryPatch.push_back(patchOfFace[std::size_t(f - mesh.internalFaceCount())]);
                boundaryId.push_back(f);
            }
        }
        faceOffsets[c] = std::int64_t(faces.size());
        std::sort(unique.begin(), unique.end());
        unique.erase(std::unique(unique.begin(), unique.end()), unique.end());
        connectivity.insert(connectivity.end(), unique.begin(), unique.end());
        offsets[c] = std::int64_t(connectivity.size());
    }
    cellFaceList = {};
    std::vector<double> pts(mesh.points.size() * 3);
    for (std::size_t i = 0; i < mesh.points.size(); ++i) {
        pts[3 * i] = mesh.points[i].x;
        pts[3 * i + 1] = mesh.points[i].y;
        pts[3 * i + 2] = mesh.points[i].z;
    }
    std::vector<std::int32_t> zoneOfCell(nc, -1);
    std::vector<std::string> zoneNames, patchNames, patchTypes, partners;
    for (std::size_t z = 0; z < mesh.cellZones.size(); ++z) {
        zoneNames.push_back(mesh.cellZones[z].name);
        for (std::int32_t c : mesh.cellZones[z].cells) zoneOfCell[std::size_t(c)] = std::int32_t(z);
    }
    for (const BoundaryPatch& p : mesh.patches) {
        patchNames.push_back(p.name);
        patchTypes.push_back(p.type);
        partners.push_back(p.neighbourPatch);
    }

    std::vector<Block> blocks;
    blocks.push_back({"Float64", "Points", 3, asBytes(pts)});
    blocks.push_back({"Int32", "connectivity", 1, asBytes(connectivity)});
    blocks.push_back({"Int64", "offsets", 1, asBytes(offsets)});
    blocks.push_back({"UInt8", "types", 1, asBytes(types)});
    blocks.push_back({"Int32", "faces", 1, asBytes(faces)});
    blocks.push_back({"Int64", "faceoffsets", 1, asBytes(faceOffsets)});
    const std::size_t firstCellData = blocks.size();
    for (const CellField& f : cellFields) {
        if (f.values.size() != nc * std::size_t(f.components))
            throw Error(path + ": cell field '" + f.name + "' has " +
                        std::to_string(f.values.size()) + " values for " + std::to_string(nc) +
                        " cells");
        blocks.push_back({"Float64", f.name, f.components, asBytes(f.values)});
    }
    if (!mesh.cellZones.empty()) blocks.push_back({"Int32", "CellZone", 1, asBytes(zoneOfCell)});
    const std::size_t firstPointData = blocks.size();
    for (const CellField& f : pointFields) {
        if (f.values.size() != mesh.points.size() * std::size_t(f.components))
            throw Error(path + ": point field '" + f.name + "' has the wrong size");
        blocks.push_back({"Float64", f.name, f.components, asBytes(f.values)});
    }
    const std::size_t firstFieldData = blocks.size();
    blocks.push_back({"UInt8", "PatchNames", 1, fieldNames(patchNames)});
    blocks.push_back({"UInt8", "PatchTypes", 1, fieldNames(patchTypes)});
    blocks.push_back({"UInt8", "PatchPartners", 1, fieldNames(partners)});
    blocks.push_back({"Int64", "BoundaryFacePatch", 1, asBytes(boundaryPatch)});
    blocks.push_back({"Int64", "BoundaryFaceId", 1, asBytes(boundaryId)});
    blocks.push_back({"UInt8", "CellZoneNames", 1, fieldNames(zoneNames)});

    std::string xml;
    std::uint64_t offset = 0;
    auto array = [&](const Block& b, const char* indent) {
        xml += std::string(indent) + "<DataArray type=\"" + b.type + "\" Name=\"" +
               xmlEscape(b.name) + "\"";
        if (b.components != 1)
            xml += " NumberOfComponents=\"" + std::to_string(b.components) + "\"";
        if (b.type == "UInt8" && b.name.find("Names") != std::string::npos) xml += "";
        std::size_t tuples = b.bytes.size() /
                             (b.type == "UInt8" ? 1 : (b.type == "Int32" ? 4 : 8)) /
                             std::size_t(b.components);
        if (&b >= &blocks[firstFieldData])
            xml += " NumberOfTuples=\"" + std::to_string(tuples) + "\"";
        xml += " format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
        offset += 8 + b.bytes.size();
    };
    xml += "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
           "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
    xml += "  <UnstructuredGrid>\n    <FieldData>\n";
    for (std::size_t i = firstFieldData; i < blocks.size(); ++i) array(blocks[i], "      ");
    xml += "    </FieldData>\n";
    // FieldData blocks must come first in the appended section because offsets grow in
    // document order: lay the appended data out in that order.
    std::vector<std::size_t> order;
    for (std::size_t i = firstFieldData; i < blocks.size(); ++i) order.push_back(i);
    xml += "    <Piece NumberOfPoints=\"" + std::to_string(mesh.points.size()) +
           "\" NumberOfCells=\"" + std::to_string(nc) + "\">\n";
    if (firstPointData < firstFieldData) {
        xml += "      <PointData>\n";
        for (std::size_t i = firstPointData; i < firstFieldData; ++i) {
            array(blocks[i], "        ");
            order.push_back(i);
        }
        xml += "      </PointData>\n";
    }
    if (firstCellData < firstPointData) {
        xml += "      <CellData>\n";
        for (std::size_t i = firstCellData; i < firstPointData; ++i) {
            array(blocks[i], "        ");
            order.push_back(i);
        }
        xml += "      </CellData>\n";
    }
    xml += "      <Points>\n";
    array(blocks[0], "        ");
    order.push_back(0);
    xml += "      </Points>\n      <Cells>\n";
    for (std::size_t i = 1; i < firstCellData; ++i) {
        array(blocks[i], "        ");
        order.push_back(i);
    }
    xml += "      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n  <AppendedData "
           "encoding=\"raw\">\n   _";
    writeFileAtomically(path, [&](std::ostream& out) {
        out.write(xml.data(), std::streamsize(xml.size()));
        for (std::size_t i : order) {
            const std::uint64_t n = blocks[i].bytes.size();
            out.write(reinterpret_cast<const char*>(&n), 8);
            out.write(blocks[i].bytes.data(), std::streamsize(n));
        }
        out << "\n  </AppendedData>\n</VTKFile>\n";
    });
}

// ---------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------

namespace {

struct ArrayInfo {
    std::map<std::string, std::string> attr;
    std::string inlineText;  ///< for ascii / binary (base64)
};

/// An integer attribute (`fallback` when absent). @throws InputError naming the file, the
/// place and the attribute when it is not a non-negative integer
std::int64_t integerAttribute(const std::map<std::string, std::string>& attr, const char* name,
                              std::int64_t fallback, const std::string& file, const Place& place) {
    const auto it = attr.find(name);
    if (it == attr.end()) return fallback;
    std::int64_t v = 0;
    const char* first = it->second.data();
    const char* last = first + it->second.size();
    const auto r = std::from_chars(first, last, v);
    if (r.ec != std::errc() || r.ptr != last || v < 0)
        throw InputError(file, place,
                         std::string(name) + "=\"" + it->second +
                             "\" is not a non-negative integer");
    return v;
}

std::map<std::string, std::string> attributes(const std::string& tag) {
    std::map<std::string, std::string> a;
    std::size_t i = 0;
    while (true) {
        const auto eq = tag.find('=', i);
        if (eq == std::string::npos) break;
        std::size_t k = eq;
        while (k > 0 && std::isspace(static_cast<unsigned char>(tag[k - 1]))) --k;
        std::size_t b = k;
        while (b > 0 && !std::isspace(static_cast<unsigned char>(tag[b - 1]))) --b;
        const auto q1 = tag.find('"', eq);
        const auto q2 = q1 == std::string::npos ? std::string::npos : tag.find('"', q1 + 1);
        if (q2 == std::string::npos) break;
        a[tag.substr(b, k - b)] = tag.substr(q1 + 1, q2 - q1 - 1);
        i = q2 + 1;
    }
    return a;
}

std::string base64Decode(const std::string& in) {
    static int table[256];
    static bool init = false;
    if (!init) {
        std::fill(std::begin(table), std::end(table), -1);
        const char* chars = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        for (int i = 0; i < 64; ++i) table[static_cast<unsigned char>(chars[i])] = i;
        init = true;
    }
    std::string out;
    int buffer = 0, bits = 0;
    for (char c : in) {
        if (c == '=') {
            buffer = 0;
            bits = 0;
            continue;
        }  // padding ends a chunk
        const int v = table[static_cast<unsigned char>(c)];
        if (v < 0) continue;
        buffer = (buffer << 6) | v;
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out.push_back(char((buffer >> bits) & 0xff));
        }
    }
    return out;
}

int typeSize(const std::string& t, const std::string& file) {
    if (t == "Float64" || t == "Int64" || t == "UInt64") return 8;
    if (t == "Float32" || t == "Int32" || t == "UInt32") return 4;
    if (t == "Int16" || t == "UInt16") return 2;
    if (t == "Int8" || t == "UInt8") return 1;
    throw InputError(file, "", "unsupported data type '" + t + "'");
}

/// Converts raw little-endian values of `type` to doubles.
std::vector<double> toDoubles(const std::string& bytes, const std::string& type,
                              const std::string& file) {
    const int size = typeSize(type, file);
    if (bytes.size() % std::size_t(size))
        throw InputError(file, "", "data array size is not a multiple of its type");
    std::vector<double> v(bytes.size() / std::size_t(size));
    const char* p = bytes.data();
    for (std::size_t i = 0; i < v.size(); ++i, p += size) {
        if (type == "Float64") {
            double x;
            std::memcpy(&x, p, 8);
            v[i] = x;
        } else if (type == "Float32") {
            float x;
            std::memcpy(&x, p, 4);
            v[i] = x;
        } else if (type == "Int64") {
            std::int64_t x;
            std::memcpy(&x, p, 8);
            v[i] = double(x);
        } else if (type == "UInt64") {
            std::uint64_t x;
            std::memcpy(&x, p, 8);
            v[i] = double(x);
        } else if (type == "Int32") {
            std::int32_t x;
            std::memcpy(&x, p, 4);
            v[i] = x;
        } else if (type == "UInt32") {
            std::uint32_t x;
            std::memcpy(&x, p, 4);
            v[i] = x;
        } else if (type == "Int16") {
            std::int16_t x;
            std::memcpy(&x, p, 2);
            v[i] = x;
        } else if (type == "UInt16") {
            std::uint16_t x;
            std::memcpy(&x, p, 2);
            v[i] = x;
        } else if (type == "Int8") {
            v[i] = double(static_cast<std::int8_t>(*p));
        } else {
            v[i] = double(static_cast<std::uint8_t>(*p));
        }
    }
    return v;
}

}  // namespace

namespace {

/// A VTU file's XML part as the reader needs it: the file's attributes, where the appended
/// data starts, and every data array with its section (FieldData, PointData, CellData, Points,
/// Cells), read in one pass; arrays decoded on request.
class VtuDocument {
public:
    /// @throws InputError for what is not a supported VTU file
    explicit VtuDocument(const std::string& path);

    struct Found {
        std::string section;
        ArrayInfo info;
    };
    const std::string path, text;
    std::string xmlPart;
    std::vector<Found> arrays;

    /// The raw little-endian values of an array (appended, base64 or ASCII).
    std::string bytesOf(const ArrayInfo& a) const;
    /// The array `name` of section `sec` (the first of the section when `name` is empty).
    const ArrayInfo* find(const std::string& sec, const std::string& name) const {
        for (const Found& f : arrays)
            if (f.section == sec &&
                (name.empty() || (f.info.attr.count("Name") && f.info.attr.at("Name") == name)))
                return &f.info;
        return nullptr;
    }
    std::vector<double> doubles(const ArrayInfo* a) const {
        return toDoubles(bytesOf(*a), a->attr.count("type") ? a->attr.at("type") : "Float32", path);
    }
    std::vector<std::int64_t> ints(const ArrayInfo* a) const {
        const std::vector<double> d = doubles(a);
        std::vector<std::int64_t> v(d.size());
        for (std::size_t i = 0; i < d.size(); ++i) {
            // A connectivity, offset or type value must be a whole number an index can hold
            // (a float array's 1e29 or NaN cast to an integer is undefined: found by fuzz_vtu).
            if (!(std::fabs(d[i]) < 9.0e15) || d[i] != std::floor(d[i]))
                throw InputError(path, "",
                                 "array '" + (a->attr.count("Name") ? a->attr.at("Name") : "?") +
                                     "': value " + std::to_string(d[i]) + " at index " +
                                     std::to_string(i) + " is not a whole number in range");
            v[i] = std::int64_t(d[i]);
        }
        return v;
    }
    /// A FieldData array of newline-terminated names (ours: patch and zone names).
    std::vector<std::string> names(const char* n) const {
        std::vector<std::string> v;
        if (const ArrayInfo* a = find("FieldData", n)) {
            const std::string s = bytesOf(*a);
            std::size_t b = 0;
            for (std::size_t i = 0; i < s.size(); ++i)
                if (s[i] == '\n') {
                    v.push_back(s.substr(b, i - b));
                    b = i + 1;
                }
        }
        return v;
    }

private:
    bool header64 = false;
    std::size_t appended = std::string::npos;  ///< where the appended data starts
};

VtuDocument::VtuDocument(const std::string& file) : path(file), text(readFileBytes(file)) {

    if (text.find("<VTKFile") == std::string::npos)
        throw InputError(path, "", "not a VTK XML file (no <VTKFile>)");
    const std::size_t fileTag = text.find("<VTKFile");
    const auto fileAttr = attributes(text.substr(fileTag, text.find('>', fileTag) - fileTag));
    if (fileAttr.count("type") && fileAttr.at("type") != "UnstructuredGrid")
        throw InputError(path, "",
                         "VTK file of type " + fileAttr.at("type") + "; expected UnstructuredGrid");
    if (fileAttr.count("compressor"))
        throw InputError(path, "", "compressed VTU files are not supported");
    if (fileAttr.count("byte_order") && fileAttr.at("byte_order") != "LittleEndian")
        throw InputError(path, "", "big-endian VTU files are not supported");
    header64 = fileAttr.count("header_type") && fileAttr.at("header_type") == "UInt64";
    // Appended data start.
    const std::size_t appTag = text.find("<AppendedData");
    if (appTag != std::string::npos) {
        const auto a = attributes(text.substr(appTag, text.find('>', appTag) - appTag));
        if (a.count("encoding") && a.at("encoding") != "raw")
            throw InputError(path, "", "only raw appended data is supported");
        appended = text.find('_', appTag);
        if (appended == std::string::npos)
            throw InputError(path, "", "appended data without '_' marker");
        ++appended;
    }
    xmlPart = text.substr(0, appTag == std::string::npos ? text.size() : appTag);
    // Collect arrays with their section (FieldData, PointData, CellData, Points, Cells).
    std::string section;
    for (std::size_t i = xmlPart.find('<'); i != std::string::npos; i = xmlPart.find('<', i + 1)) {
        const std::size_t end = xmlPart.find('>', i);
        if (end == std::string::npos) throw InputError(path, "", "unterminated XML tag");
        const std::string tag = xmlPart.substr(i + 1, end - i - 1);
        for (const char* s : {"FieldData", "PointData", "CellData", "Points", "Cells"}) {
            const std::string name(s);
            if (tag.compare(0, name.size(), name) == 0 &&
                (tag.size() == name.size() ||
                 !std::isalpha(static_cast<unsigned char>(tag[name.size()]))))
                section = name;
            if (tag == "/" + name) section.clear();
        }
        if (tag.compare(0, 9, "DataArray") == 0) {
            Found f{section, {attributes(tag), {}}};
            if (tag.back() != '/') {
                const std::size_t close = xmlPart.find("</DataArray>", end);
                if (close == std::string::npos)
                    throw InputError(path, "", "unterminated DataArray");
                f.info.inlineText = xmlPart.substr(end + 1, close - end - 1);
            }
            arrays.push_back(std::move(f));
        }
    }
}

std::string VtuDocument::bytesOf(const ArrayInfo& a) const {
    const std::string format = a.attr.count("format") ? a.attr.at("format") : "ascii";
    const std::string type = a.attr.count("type") ? a.attr.at("type") : "Float32";
    const int size = typeSize(type, path);
    if (format == "appended") {
        if (appended == std::string::npos)
            throw InputError(path, "", "appended array without AppendedData");
        const std::uint64_t off =
            std::uint64_t(integerAttribute(a.attr, "offset", 0, path, "DataArray"));
        const std::size_t at = appended + std::size_t(off);
        const std::size_t hs = header64 ? 8 : 4;
        if (at + hs > text.size()) throw InputError(path, "", "appended data truncated");
        std::uint64_t n = 0;
        std::memcpy(&n, text.data() + at, hs);
        if (at + hs + n > text.size())
            throw InputError(path, "",
                             "appended array of " + std::to_string(n) +
                                 " bytes runs past the end (truncated)");
        return text.substr(at + hs, std::size_t(n));
    }
    if (format == "binary") {
        const std::string raw = base64Decode(a.inlineText);
        const std::size_t hs = header64 ? 8 : 4;
        if (raw.size() < hs) throw InputError(path, "", "binary array too short");
        std::uint64_t n = 0;
        std::memcpy(&n, raw.data(), hs);
        if (hs + n > raw.size()) throw InputError(path, "", "binary array truncated");
        return raw.substr(hs, std::size_t(n));
    }
    // ascii
    std::string out;
    const char* p = a.inlineText.c_str();
    char* end = nullptr;
    for (;;) {
        while (*p && std::isspace(static_cast<unsigned char>(*p))) ++p;
        if (!*p) break;
        const double v = std::strtod(p, &end);
        if (end == p) throw InputError(path, "", "bad number in ASCII data array");
        p = end;
        char buf[8];
        if (type == "Float64") {
            std::memcpy(buf, &v, 8);
        } else if (type == "Float32") {
            const float f = float(v);
            std::memcpy(buf, &f, 4);
        } else if (size == 8) {
            const std::int64_t x = std::int64_t(v);
            std::memcpy(buf, &x, 8);
        } else if (size == 4) {
            const std::int32_t x = std::int32_t(v);
            std::memcpy(buf, &x, 4);
        } else if (size == 2) {
            const std::int16_t x = std::int16_t(v);
            std::memcpy(buf, &x, 2);
        } else {
            buf[0] = char(std::int64_t(v));
        }
        out.append(buf, std::size_t(size));
    }
    return out;
}

/// The points, checked against the piece's count.
std::vector<Vec3> readPoints(const VtuDocument& doc, std::int64_t np) {
    const std::string& path = doc.path;
    const ArrayInfo* pa = doc.find("Points", "");
    if (!pa)
        throw InputError(path, "", "missing Points or Cells arrays (connectivity, offsets, types)");
    const std::vector<double> pv = doc.doubles(pa);
    if (std::int64_t(pv.size()) != 3 * np)
        throw InputError(path, "Points",
                         "has " + std::to_string(pv.size()) + " values for " + std::to_string(np) +
                             " points");
    std::vector<Vec3> points(static_cast<std::size_t>(np));
    for (std::size_t i = 0; i < points.size(); ++i) {
        points[i] = {pv[3 * i], pv[3 * i + 1], pv[3 * i + 2]};
        if (!isFinite(points[i]))
            throw InputError(path, "point " + std::to_string(i), "is not finite");
    }
    return points;
}

/// The faces of the cells (standard shapes by VTK's local numbering, polyhedra from their face
/// streams), each shared face once with its two cells.
void readCellFaces(const VtuDocument& doc, std::int64_t np, std::int64_t nc,
                   std::vector<std::int32_t>& facePts, std::vector<RawFace>& faces) {
    const std::string& path = doc.path;
    const ArrayInfo* conn = doc.find("Cells", "connectivity");
    const ArrayInfo* offs = doc.find("Cells", "offsets");
    const ArrayInfo* typ = doc.find("Cells", "types");
    if (!conn || !offs || !typ)
        throw InputError(path, "", "missing Points or Cells arrays (connectivity, offsets, types)");
    const std::vector<std::int64_t> connectivity = doc.ints(conn), offsets = doc.ints(offs),
                                    types = doc.ints(typ);
    if (std::int64_t(offsets.size()) != nc || std::int64_t(types.size()) != nc)
        throw InputError(path, "Cells", "offsets/types do not match the cell count");
    std::vector<std::int64_t> faceStream, faceOffsets;
    if (const ArrayInfo* fa = doc.find("Cells", "faces")) faceStream = doc.ints(fa);
    if (const ArrayInfo* fo = doc.find("Cells", "faceoffsets")) faceOffsets = doc.ints(fo);

    // Cell faces, outward, in VTK's local numbering for the standard shapes.
    static const std::vector<std::vector<int>> tetFaces{{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
    static const std::vector<std::vector<int>> hexFaces{{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                                        {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
    static const std::vector<std::vector<int>> wedgeFaces{
        {0, 1, 2}, {3, 5, 4}, {0, 3, 4, 1}, {1, 4, 5, 2}, {2, 5, 3, 0}};
    static const std::vector<std::vector<int>> pyramidFaces{
        {0, 3, 2, 1}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};
    struct KeyHash {
        std::size_t operator()(const std::vector<std::int32_t>& k) const {
            std::size_t h = 1469598103934665603ull;
            for (std::int32_t v : k) h = (h ^ std::size_t(v)) * 1099511628211ull;
            return h;
        }
    };
    std::unordered_map<std::vector<std::int32_t>, std::size_t, KeyHash> open;
    std::vector<std::int64_t> boundaryOrder;  // faces seen once, in order
    std::vector<std::int32_t> poly, key;
    auto addCellFace = [&](std::int32_t cell, const std::vector<std::int32_t>& pts) {
        for (std::int32_t p : pts)
            if (p < 0 || p >= np)
                throw InputError(path, "cell " + std::to_string(cell),
                                 "refers to point " + std::to_string(p));
        key = pts;
        std::sort(key.begin(), key.end());
        auto it = open.find(key);
        if (it != open.end()) {
            RawFace& r = faces[it->second];
            if (r.neighbour >= 0)
                throw InputError(path, "cell " + std::to_string(cell),
                                 "shares a face with more than one other cell");
            r.neighbour = cell;
            return;
        }
        RawFace r{std::int64_t(facePts.size()), std::int32_t(pts.size()), cell, -1, 0};
        facePts.insert(facePts.end(), pts.begin(), pts.end());
        open.emplace(key, faces.size());
        faces.push_back(r);
    };
    std::int64_t prev = 0;
    for (std::int64_t c = 0; c < nc; ++c) {
        const std::int64_t end = offsets[std::size_t(c)];
        if (end < prev || end > std::int64_t(connectivity.size()))
            throw InputError(path, "cell " + std::to_string(c),
                             "offsets are not increasing or run past the connectivity");
        const std::int64_t n = end - prev;
        const std::int64_t type = types[std::size_t(c)];
        const std::vector<std::vector<int>>* table = nullptr;
        std::size_t expected = 0;
        if (type == kVtkTetra) {
            table = &tetFaces;
            expected = 4;
        } else if (type == kVtkHexahedron) {
            table = &hexFaces;
            expected = 8;
        } else if (type == kVtkWedge) {
            table = &wedgeFaces;
            expected = 6;
        } else if (type == kVtkPyramid) {
            table = &pyramidFaces;
            expected = 5;
        }
        if (table) {
            if (std::size_t(n) != expected)
                throw InputError(path, "cell " + std::to_string(c),
                                 "has " + std::to_string(n) + " points; its type needs " +
                                     std::to_string(expected));
            for (const auto& f : *table) {
                poly.clear();
                for (int k : f) poly.push_back(std::int32_t(connectivity[std::size_t(prev + k)]));
                addCellFace(std::int32_t(c), poly);
            }
        } else if (type == kVtkPolyhedron) {
            if (faceOffsets.size() != std::size_t(nc))
                throw InputError(path, "cell " + std::to_string(c),
                                 "polyhedron without faces/faceoffsets arrays");
            const std::int64_t fend = faceOffsets[std::size_t(c)];
            std::int64_t fpos = c == 0 ? 0 : faceOffsets[std::size_t(c - 1)];
            if (fpos < 0 || fend > std::int64_t(faceStream.size()) || fpos >= fend)
                throw InputError(path, "cell " + std::to_string(c), "face offsets out of range");
            const std::int64_t nf = faceStream[std::size_t(fpos++)];
            for (std::int64_t k = 0; k < nf; ++k) {
                if (fpos >= fend)
                    throw InputError(path, "cell " + std::to_string(c), "face list truncated");
                const std::int64_t m = faceStream[std::size_t(fpos++)];
                if (m < 3 || fpos + m > fend)
                    throw InputError(path, "cell " + std::to_string(c),
                                     "bad face in the face list");
                poly.assign(faceStream.begin() + fpos, faceStream.begin() + fpos + m);
                fpos += m;
                addCellFace(std::int32_t(c), poly);
            }
        } else {
            throw InputError(path, "cell " + std::to_string(c),
                             "unsupported VTK cell type " + std::to_string(type));
        }
        prev = end;
    }
}

/// Our patches from the FieldData (the boundary faces put back in their original order), else
/// one patch "boundary".
std::vector<BoundaryPatch> readPatches(const VtuDocument& doc, std::vector<RawFace>& faces) {
    const std::string& path = doc.path;
    const std::vector<std::string> patchNames = doc.names("PatchNames"),
                                   patchTypes = doc.names("PatchTypes"),
                                   partners = doc.names("PatchPartners");
    std::vector<std::int64_t> patchOfBoundary, idOfBoundary;
    if (const ArrayInfo* a = doc.find("FieldData", "BoundaryFacePatch"))
        patchOfBoundary = doc.ints(a);
    if (const ArrayInfo* a = doc.find("FieldData", "BoundaryFaceId")) idOfBoundary = doc.ints(a);
    std::vector<BoundaryPatch> patches;
    std::size_t nb = 0;
    for (const RawFace& r : faces) nb += r.neighbour < 0;
    const bool ours =
        !patchNames.empty() && patchOfBoundary.size() == nb && idOfBoundary.size() == nb;
    if (ours) {
        for (std::size_t p = 0; p < patchNames.size(); ++p) {
            BoundaryPatch bp;
            bp.name = patchNames[p];
            bp.type = p < patchTypes.size() ? patchTypes[p] : "patch";
            bp.neighbourPatch = p < partners.size() ? partners[p] : "";
            patches.push_back(bp);
        }
        // Boundary faces in their original order (ids), tagged with their patch.
        std::vector<std::size_t> bfaces;
        for (std::size_t f = 0; f < faces.size(); ++f)
            if (faces[f].neighbour < 0) bfaces.push_back(f);
        std::vector<std::size_t> perm(nb);
        for (std::size_t k = 0; k < nb; ++k) perm[k] = k;
        std::sort(perm.begin(), perm.end(),
                  [&](std::size_t a, std::size_t b) { return idOfBoundary[a] < idOfBoundary[b]; });
        std::vector<RawFace> reordered;
        std::vector<RawFace> internal;
        for (const RawFace& r : faces)
            if (r.neighbour >= 0) internal.push_back(r);
        for (std::size_t k : perm) {
            RawFace r = faces[bfaces[k]];
            if (patchOfBoundary[k] < 0 || patchOfBoundary[k] >= std::int64_t(patches.size()))
                throw InputError(path, "BoundaryFacePatch", "patch index out of range");
            r.patch = std::int32_t(patchOfBoundary[k]);
            reordered.push_back(r);
        }
        faces = internal;
        faces.insert(faces.end(), reordered.begin(), reordered.end());
    } else {
        BoundaryPatch bp;
        bp.name = "boundary";
        patches.push_back(bp);
    }
    return patches;
}

/// Our cell zones (CellZoneNames and the cell data CellZone).
void readZones(const VtuDocument& doc, std::int64_t nc, VolumeMesh& mesh) {
    const std::vector<std::string> zoneNames = doc.names("CellZoneNames");
    std::vector<std::int64_t> zoneOfCell;
    if (const ArrayInfo* a = doc.find("CellData", "CellZone")) zoneOfCell = doc.ints(a);
    if (!zoneNames.empty() && zoneOfCell.size() == std::size_t(nc)) {
        mesh.cellZones.resize(zoneNames.size());
        for (std::size_t z = 0; z < zoneNames.size(); ++z) mesh.cellZones[z].name = zoneNames[z];
        for (std::int64_t c = 0; c < nc; ++c) {
            const std::int64_t z = zoneOfCell[std::size_t(c)];
            if (z >= 0 && z < std::int64_t(zoneNames.size()))
                mesh.cellZones[std::size_t(z)].cells.push_back(std::int32_t(c));
        }
    }
}

/// The cell data arrays (but CellZone) as fields.
void readCellFields(const VtuDocument& doc, std::int64_t nc, std::vector<CellField>& fieldsOut) {
    const std::string& path = doc.path;
    for (const VtuDocument::Found& f : doc.arrays) {
        if (f.section != "CellData" || !f.info.attr.count("Name") ||
            f.info.attr.at("Name") == "CellZone")
            continue;
        CellField cf;
        cf.name = f.info.attr.at("Name");
        cf.components = f.info.attr.count("NumberOfComponents")
                            ? int(std::min<std::int64_t>(
                                  integerAttribute(f.info.attr, "NumberOfComponents", 1, path,
                                                   "CellData " + f.info.attr.at("Name")),
                                  1 << 20))
                            : 1;
        cf.values = doc.doubles(&f.info);
        if (cf.values.size() != std::size_t(nc) * std::size_t(cf.components))
            throw InputError(path, "CellData " + cf.name, "has the wrong number of values");
        fieldsOut.push_back(std::move(cf));
    }
}

}  // namespace

VolumeMesh readVtu(const std::string& path, std::vector<CellField>* fieldsOut) {
    const VtuDocument doc(path);
    const std::string& xmlPart = doc.xmlPart;
    const std::string& text = doc.text;
    const std::size_t pieceTag = xmlPart.find("<Piece");
    if (pieceTag == std::string::npos) throw InputError(path, "", "no <Piece>");
    const auto pieceAttr =
        attributes(xmlPart.substr(pieceTag, xmlPart.find('>', pieceTag) - pieceTag));
    const std::int64_t np = integerAttribute(pieceAttr, "NumberOfPoints", 0, path, "Piece");
    const std::int64_t nc = integerAttribute(pieceAttr, "NumberOfCells", 0, path, "Piece");
    if (np < 0 || nc < 0 || std::uint64_t(np) > text.size() || std::uint64_t(nc) > text.size())
        throw InputError(path, "Piece", "point or cell count is impossible for the file size");
    std::vector<Vec3> points = readPoints(doc, np);
    std::vector<std::int32_t> facePts;
    std::vector<RawFace> faces;
    readCellFaces(doc, np, nc, facePts, faces);
    const std::vector<BoundaryPatch> patches = readPatches(doc, faces);
    VolumeMesh mesh =
        assembleMesh(std::move(points), facePts, faces, std::int32_t(nc), patches, path);
    readZones(doc, nc, mesh);
    if (fieldsOut) readCellFields(doc, nc, *fieldsOut);
    return mesh;
}

}  // namespace flowsculpt
