#include "app/Case.h"

#include "engine/AtomicFile.h"
#include "engine/Document.h"
#include "engine/Error.h"
#include "engine/Progress.h"
#include "engine/TomlSupport.h"
#include "engine/ToolFile.h"

#include <filesystem>

namespace flowsculpt::app {

namespace fs = std::filesystem;
using toml_support::TableReader;

namespace {

int boxFaceIndex(const std::string& name) {
    for (int f = 0; f < 6; ++f)
        if (name == boxFaceName(f)) return f;
    return -1;
}

const toml::table* subTable(const TableReader& r, std::string_view key) {
    const toml::node* n = r.node(key);
    if (!n) return nullptr;
    if (!n->as_table()) r.fail(key, "must be a table");
    return n->as_table();
}

std::string resolve(const std::string& dir, const std::string& p) {
    const fs::path path(p);
    return path.is_relative() ? (fs::path(dir) / path).lexically_normal().string() : p;
}

}  // namespace

CaseFile readCase(const std::string& path) {
    CaseFile c;
    c.path = path;
    c.directory = fs::path(path).parent_path().string();
    const std::string text = readFileBytes(path);
    const toml::table doc = toml_support::parseDocument(text, path);
    const TableReader top(doc, path, "");
    top.allowOnly({"geometry", "domain", "refine", "tool", "flow", "solver", "output", "study"});

    // [geometry]
    const toml::table* geometry = subTable(top, "geometry");
    if (!geometry) throw InputError(path, "", "missing [geometry] table (with surface = \"...\")");
    const TableReader g(*geometry, path, "geometry");
    g.allowOnly({"surface", "tools", "voxel"});
    const auto surface = g.string("surface");
    if (!surface) g.fail("surface", "is required (an STL or OBJ file)");
    c.surface = resolve(c.directory, *surface);
    if (!fs::exists(c.surface)) g.fail("surface", "names '" + c.surface + "', which does not exist");
    if (auto tools = g.string("tools")) {
        c.toolsFile = resolve(c.directory, *tools);
        if (!fs::exists(c.toolsFile)) g.fail("tools", "names '" + c.toolsFile + "', which does not exist");
        c.tools = readToolFile(c.toolsFile);
        resolveToolPaths(c.tools, fs::path(c.toolsFile).parent_path().string());
    }
    if (auto v = g.number("voxel")) {
        if (!(*v > 0)) g.fail("voxel", "must be positive");
        c.voxel = *v;
    }
    // [[tool]] tables (parsed by the engine's reader, which checks them).
    std::vector<Tool> caseTools = parseTomlTools(text, path);
    resolveToolPaths(caseTools, c.directory);
    c.tools.insert(c.tools.end(), caseTools.begin(), caseTools.end());

    // [domain]
    const toml::table* domain = subTable(top, "domain");
    if (domain) {
        c.hasDomain = true;
        const TableReader d(*domain, path, "domain");
        d.allowOnly({"min", "max", "cells", "levels", "buffer", "seed", "patches", "periodic", "memory_budget"});
        MesherSettings& m = c.mesher;
        m.domain.min = d.requireVec3("min");
        m.domain.max = d.requireVec3("max");
        for (int a = 0; a < 3; ++a)
            if (!(m.domain.min[a] < m.domain.max[a])) d.fail("max", "must be greater than domain.min in every direction");
        const toml::node* cells = d.node("cells");
        if (!cells) d.fail("cells", "is required ([nx, ny, nz] level-0 cells)");
        const toml::array* ca = cells->as_array();
        if (!ca || ca->size() != 3) d.fail("cells", "must be an array of three integers");
        for (int a = 0; a < 3; ++a) {
            const auto* v = (*ca)[std::size_t(a)].as_integer();
            if (!v) d.fail("cells", "must be an array of three integers");
            if (v->get() < 1) d.fail("cells", "must be at least 1 in every direction (got " + std::to_string(v->get()) + ")");
            if (v->get() > 100000) d.fail("cells", "is unreasonably large (" + std::to_string(v->get()) + ")");
            m.cells[std::size_t(a)] = int(v->get());
        }
        if (auto l = d.integer("levels")) {
            if (*l < 0 || *l > 16) d.fail("levels", "must be between 0 and 16");
            m.levels = int(*l);
        }
        if (auto b = d.integer("buffer")) {
            if (*b < 0 || *b > 64) d.fail("buffer", "must be between 0 and 64");
            m.buffer = int(*b);
        }
        if (auto s = d.vec3("seed")) {
            if (!m.domain.contains(*s)) d.fail("seed", "lies outside the domain box");
            m.seed = *s;
            c.seedLine = toml_support::lineOf(d.node("seed"));
        }
        if (auto mb = d.number("memory_budget")) {
            if (!(*mb > 0)) d.fail("memory_budget", "must be positive (bytes)");
            m.memoryBudgetBytes = *mb;
        }
        if (const toml::table* patches = subTable(d, "patches")) {
            const TableReader pr(*patches, path, "domain.patches");
            pr.allowOnly({"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"});
            for (int f = 0; f < 6; ++f) {
                if (auto name = pr.string(boxFaceName(f))) {
                    if (name->empty() || name->find_first_of(" \t(){};\"") != std::string::npos)
                        pr.fail(boxFaceName(f), "must be a non-empty name without spaces or brackets");
                    m.patchNames[std::size_t(f)] = *name;
                }
            }
        }
        for (int f = 0; f < 6; ++f)
            if (m.patchNames[std::size_t(f)].find("wall") != std::string::npos) m.patchTypes[std::size_t(f)] = "wall";
        if (const toml::node* per = d.node("periodic")) {
            const toml::array* arr = per->as_array();
            if (!arr) d.fail("periodic", "must be an array of tables ([[domain.periodic]])");
            for (std::size_t i = 0; i < arr->size(); ++i) {
                const toml::table* t = (*arr)[i].as_table();
                if (!t) d.fail("periodic", "entries must be tables with pair = [\"ymin\", \"ymax\"]");
                const TableReader pr(*t, path, "domain.periodic[" + std::to_string(i + 1) + "]");
                pr.allowOnly({"pair"});
                const toml::node* pair = pr.node("pair");
                const toml::array* pa = pair ? pair->as_array() : nullptr;
                if (!pa || pa->size() != 2 || !(*pa)[0].as_string() || !(*pa)[1].as_string())
                    pr.fail("pair", "must be two box face names, e.g. [\"ymin\", \"ymax\"]");
                const int a = boxFaceIndex((*pa)[0].as_string()->get()), b = boxFaceIndex((*pa)[1].as_string()->get());
                if (a < 0 || b < 0 || a / 2 != b / 2 || a == b)
                    pr.fail("pair", "must name two opposite faces of the box (xmin/xmax, ymin/ymax or zmin/zmax)");
                m.periodic.push_back({std::min(a, b), std::max(a, b)});
            }
        }
        // [[refine]]
        if (const toml::node* refine = top.node("refine")) {
            const toml::array* arr = refine->as_array();
            if (!arr) top.fail("refine", "must be an array of tables ([[refine]])");
            for (std::size_t i = 0; i < arr->size(); ++i) {
                const toml::table* t = (*arr)[i].as_table();
                if (!t) top.fail("refine", "entries must be tables");
                const TableReader rr(*t, path, "refine[" + std::to_string(i + 1) + "]");
                rr.allowOnly({"min", "max", "level"});
                RefinementBox box;
                box.box.min = rr.requireVec3("min");
                box.box.max = rr.requireVec3("max");
                for (int a = 0; a < 3; ++a)
                    if (!(box.box.min[a] < box.box.max[a])) rr.fail("max", "must be greater than min in every direction");
                const auto level = rr.integer("level");
                if (!level) rr.fail("level", "is required (an integer)");
                if (*level < 0 || *level > 16) rr.fail("level", "must be between 0 and 16");
                box.level = int(*level);
                m.refine.push_back(box);
            }
        }
        const int maxCells = std::max({m.cells[0], m.cells[1], m.cells[2]});
        if ((std::int64_t(maxCells) << m.levels) >= (1 << 21) - 1)
            d.fail("levels", "with these cells exceeds 2097151 finest cells per direction");
    } else if (top.has("refine")) {
        top.fail("refine", "needs a [domain] table");
    }
    return c;
}

double caseVoxel(const CaseFile& c) {
    if (c.voxel > 0) return c.voxel;
    if (!c.hasDomain) return 0;
    const MesherSettings& m = c.mesher;
    double finest = 1e300;
    for (int a = 0; a < 3; ++a)
        finest = std::min(finest, (m.domain.max[a] - m.domain.min[a]) / m.cells[std::size_t(a)] / double(1 << m.levels));
    return finest;
}

void buildGeometry(const CaseFile& c, Document& doc, Progress* progress) {
    doc.baseDirectory = c.directory;
    doc.loadBase(c.surface, caseVoxel(c), progress);
    doc.pushAll(std::vector<Edit>(c.tools.begin(), c.tools.end()), progress);
}

}  // namespace flowsculpt::app
