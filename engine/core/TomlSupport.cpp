#include "engine/core/TomlSupport.h"

#include <charconv>

namespace flowsculpt::toml_support {

namespace {
/// TOML allows characters beyond ASCII only inside strings and comments. toml++ 3.3.0 reaches
/// __builtin_unreachable (undefined behaviour: found by fuzz_ffd) when it asks whether such a
/// character elsewhere is white space, and after a backslash in a basic string. This scan
/// refuses those places first, with the line, and passes everything else through unchanged.
void refuseNonAsciiOutsideStrings(const std::string& text, const std::string& file) {
    const std::size_t n = text.size();
    std::int64_t line = 1;
    auto fail = [&](const std::string& what) { throw InputError(file, lineRef(line), what); };
    auto at = [&](std::size_t i) { return i < n ? static_cast<unsigned char>(text[i]) : 0u; };
    // A quote opens a string only where a token can start (after =, [, {, a comma or at the
    // start of a line; not after a dot, which may be a number's: "-0.\"x" is one bad value). Glued to a bad value ("0\"x"), toml++ reads on through it as
    // part of that value, so what follows is outside any string (found by fuzz_tool_file).
    auto startsToken = [&](std::size_t k) {
        while (k > 0 && (text[k - 1] == ' ' || text[k - 1] == '\t')) --k;
        if (k == 0) return true;
        const char p = text[k - 1];
        return p == '\n' || p == '\r' || p == '=' || p == '[' || p == '{' || p == ',';
    };
    std::size_t i = 0;
    while (i < n) {
        const unsigned char c = at(i);
        if (c == '\n') {
            ++line;
            ++i;
        } else if (c == '#') {  // a comment: to the end of the line
            while (i < n && text[i] != '\n') ++i;
        } else if ((c == '"' || c == '\'') && startsToken(i)) {
            const bool multi = at(i + 1) == c && at(i + 2) == c;
            const std::size_t quote = multi ? 3 : 1;
            i += quote;
            while (i < n) {
                const unsigned char d = at(i);
                if (d == c && (!multi || (at(i + 1) == c && at(i + 2) == c))) {
                    i += quote;
                    // A multi-line string may end in up to two more quotes of its own.
                    while (multi && at(i) == c) ++i;
                    break;
                }
                if (d == '\n') {
                    if (!multi) break;  // unterminated: toml++ says so
                    ++line;
                } else if (d == '\\' && c == '"') {
                    // An escape. After a backslash toml++ looks for white space (a multi-line
                    // string's line-ending backslash), which must not meet a non-ASCII byte.
                    std::size_t j = i + 1;
                    while (at(j) == ' ' || at(j) == '\t' || at(j) == '\r' || at(j) == '\n') {
                        if (at(j) == '\n') ++line;
                        ++j;
                    }
                    if (at(j) >= 0x80)
                        fail("a character beyond ASCII right after a backslash in a string "
                             "(write it as \\uXXXX)");
                    i = j == i + 1 ? i + 2 : j;
                    continue;
                }
                ++i;
            }
        } else {
            if (c >= 0x80)
                fail("a character beyond ASCII outside a string or a comment (TOML allows "
                     "them only there)");
            ++i;
        }
    }
}
}  // namespace

toml::table parseDocument(const std::string& text, const std::string& file) {
    refuseNonAsciiOutsideStrings(text, file);
    try {
        return toml::parse(text, file);
    } catch (const toml::parse_error& e) {
        throw InputError(file, lineRef(e.source().begin.line), std::string(e.description()));
    }
}

namespace {
void collectKeyLines(const toml::node& node, const std::string& path, KeyLines& out) {
    if (const toml::table* t = node.as_table()) {
        for (const auto& [key, value] : *t) {
            const std::string p =
                path.empty() ? std::string(key.str()) : path + "." + std::string(key.str());
            out[p] = lineOf(&value);
            collectKeyLines(value, p, out);
        }
    } else if (const toml::array* a = node.as_array()) {
        for (std::size_t i = 0; i < a->size(); ++i)
            if ((*a)[i].is_table()) {
                const std::string p = path + "[" + std::to_string(i + 1) + "]";
                out[p] = lineOf(&(*a)[i]);
                collectKeyLines((*a)[i], p, out);
            }
    }
}
}  // namespace

KeyLines keyLines(const toml::table& document) {
    KeyLines out;
    collectKeyLines(document, "", out);
    return out;
}

std::int64_t lineOf(const toml::node* node) {
    return node ? std::int64_t(node->source().begin.line) : 0;
}

Place TableReader::where(std::string_view key) const {
    const toml::node* n = table_.get(key);
    return lineRef(n ? lineOf(n) : lineOf(&table_));
}

void TableReader::fail(std::string_view key, const std::string& what) const {
    throw InputError(file_, where(key), "'" + keyPath(key) + "' " + what, keyPath(key));
}

void TableReader::allowOnly(std::initializer_list<std::string_view> allowed) const {
    for (const auto& [key, value] : table_) {
        bool ok = false;
        for (std::string_view a : allowed) ok = ok || key.str() == a;
        if (!ok) {
            std::string list;
            for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
            throw InputError(file_, lineRef(lineOf(&value)),
                             "unknown key '" + keyPath(key.str()) + "'; expected one of: " + list,
                             keyPath(key.str()));
        }
    }
}

std::optional<double> TableReader::number(std::string_view key) const {
    const toml::node* n = table_.get(key);
    if (!n) return std::nullopt;
    double v;
    if (const auto* f = n->as_floating_point())
        v = f->get();
    else if (const auto* i = n->as_integer())
        v = double(i->get());
    else
        fail(key, "must be a number");
    if (!std::isfinite(v)) fail(key, "must be finite (got " + std::to_string(v) + ")");
    return v;
}

double TableReader::requireNumber(std::string_view key) const {
    auto v = number(key);
    if (!v) fail(key, "is required (a number)");
    return *v;
}

std::optional<std::int64_t> TableReader::integer(std::string_view key) const {
    const toml::node* n = table_.get(key);
    if (!n) return std::nullopt;
    if (const auto* i = n->as_integer()) return i->get();
    fail(key, "must be an integer");
}

std::optional<std::string> TableReader::string(std::string_view key) const {
    const toml::node* n = table_.get(key);
    if (!n) return std::nullopt;
    if (const auto* s = n->as_string()) return s->get();
    fail(key, "must be a string");
}

std::optional<bool> TableReader::boolean(std::string_view key) const {
    const toml::node* n = table_.get(key);
    if (!n) return std::nullopt;
    if (const auto* b = n->as_boolean()) return b->get();
    fail(key, "must be true or false");
}

std::optional<Vec3> TableReader::vec3(std::string_view key) const {
    const toml::node* n = table_.get(key);
    if (!n) return std::nullopt;
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3) fail(key, "must be an array of three numbers");
    Vec3 v;
    for (int i = 0; i < 3; ++i) {
        const toml::node& e = (*a)[std::size_t(i)];
        if (const auto* f = e.as_floating_point())
            v[i] = f->get();
        else if (const auto* k = e.as_integer())
            v[i] = double(k->get());
        else
            fail(key, "must be an array of three numbers");
    }
    if (!isFinite(v)) fail(key, "must have finite components");
    return v;
}

Vec3 TableReader::requireVec3(std::string_view key) const {
    auto v = vec3(key);
    if (!v) fail(key, "is required (an array of three numbers)");
    return *v;
}

std::string formatNumber(double value) {
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof buf, value);
    std::string s(buf, res.ptr);
    // TOML needs a float to look like one when it is a whole number.
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
}

}  // namespace flowsculpt::toml_support
