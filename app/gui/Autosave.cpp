#include "app/gui/Autosave.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace flowsculpt::gui {

namespace fs = std::filesystem;

std::string autosaveDirectory() {
    if (const char* d = std::getenv("FLOWSCULPT_AUTOSAVE_DIR"); d && *d) return d;
    if (const char* d = std::getenv("XDG_STATE_HOME"); d && *d)
        return (fs::path(d) / "flowsculpt").string();
    if (const char* h = std::getenv("HOME"); h && *h)
        return (fs::path(h) / ".local" / "state" / "flowsculpt").string();
    return "";
}

std::string autosavePathFor(const std::string& dir, long pid) {
    return (fs::path(dir) / ("autosave-" + std::to_string(pid) + ".toml")).string();
}

namespace {
/// The process id in "autosave-PID.toml", or -1.
long pidOf(const fs::path& file) {
    const std::string name = file.filename().string();
    const std::string head = "autosave-", tail = ".toml";
    if (name.size() <= head.size() + tail.size() || name.compare(0, head.size(), head) != 0 ||
        name.compare(name.size() - tail.size(), tail.size(), tail) != 0)
        return -1;
    const std::string digits = name.substr(head.size(), name.size() - head.size() - tail.size());
    if (digits.empty() || digits.size() > 12 ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
        return -1;
    return std::stol(digits);
}

bool running(long pid) {
    if (pid == long(::getpid())) return true;
    if (pid <= 0 || pid > 0x7fffffffL) return false;
    return ::kill(pid_t(pid), 0) == 0 || errno == EPERM;
}
}  // namespace

std::vector<std::string> recoverableAutosaves(const std::string& dir) {
    std::vector<std::pair<fs::file_time_type, std::string>> found;
    std::error_code ec;
    if (dir.empty() || !fs::is_directory(dir, ec)) return {};
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
        const long pid = pidOf(e.path());
        if (pid < 0 || running(pid) || !e.is_regular_file(ec)) continue;
        found.emplace_back(e.last_write_time(ec), e.path().string());
    }
    std::sort(found.begin(), found.end(),
              [](const auto& a, const auto& b) { return a.first > b.first; });
    std::vector<std::string> out;
    for (auto& f : found) out.push_back(std::move(f.second));
    return out;
}

void removeAutosave(const std::string& path) {
    std::error_code ec;
    const fs::path p(path);
    fs::remove(p, ec);
    fs::remove(p.parent_path() / (p.stem().string() + ".solution"), ec);
}

}  // namespace flowsculpt::gui
