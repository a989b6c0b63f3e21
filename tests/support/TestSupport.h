// FlowSculpt test helpers: tolerances in the style of MFEM's tests (absolute and relative),
// temporary folders, fixture paths, and outside tools that may skip locally but never in CI.
#pragma once

#include "engine/core/Error.h"
#include "engine/mesh/VolumeMesh.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

namespace flowsculpt::test {

/// Sum of the cells' volumes.
inline double meshVolume(const VolumeMesh& mesh) {
    std::vector<double> volume;
    std::vector<Vec3> centre;
    cellGeometry(mesh, volume, centre);
    double total = 0;
    for (double v : volume) total += v;
    return total;
}

/// |a - b| <= abs + rel * |b|
inline bool near(double a, double b, double abs, double rel) {
    return std::fabs(a - b) <= abs + rel * std::fabs(b);
}

/// Catch2 matcher: value within absolute and relative tolerance of a reference.
class NearMatcher : public Catch::MatcherBase<double> {
public:
    NearMatcher(double reference, double abs, double rel) : ref_(reference), abs_(abs), rel_(rel) {}
    bool match(const double& v) const override { return near(v, ref_, abs_, rel_); }
    std::string describe() const override {
        std::ostringstream s;
        s.precision(10);
        s << "is within " << abs_ << " + " << rel_ << " * |ref| of " << ref_ << " (rel. deviation "
          << (ref_ != 0 ? "see value" : "n/a") << ")";
        return s.str();
    }

private:
    double ref_, abs_, rel_;
};
inline NearMatcher Near(double reference, double abs, double rel) { return {reference, abs, rel}; }
inline NearMatcher NearRel(double reference, double rel) { return {reference, 0.0, rel}; }

/// Runs f, which must throw an `Exception` whose message holds every fragment (file, line,
/// key ...).
template <class Exception = flowsculpt::Error, class F>
void requireError(F&& f, std::initializer_list<std::string> fragments) {
    try {
        f();
        FAIL("expected an error");
    } catch (const Exception& e) {
        const std::string msg = e.what();
        INFO("message: " << msg);
        for (const auto& frag : fragments) CHECK(msg.find(frag) != std::string::npos);
    }
}

/// A fresh folder under the system temp dir, removed at scope exit.
class TempDir {
public:
    TempDir() {
        static int counter = 0;
        path_ = std::filesystem::temp_directory_path() /
                ("flowsculpt-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
        std::filesystem::remove_all(path_);
        std::filesystem::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    std::string file(const std::string& name) const { return (path_ / name).string(); }
    const std::filesystem::path& path() const { return path_; }

private:
    std::filesystem::path path_;
};

inline void writeText(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}
inline std::string readText(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

/// How much longer than usual waits may take: FLOWSCULPT_TEST_TIME_SCALE (the sanitizer builds
/// run several times slower and set it), else 1. Scales the tests' wait limits, which are there
/// so a broken worker fails the test instead of hanging it, never to measure speed.
inline double timeScale() {
    const char* s = std::getenv("FLOWSCULPT_TEST_TIME_SCALE");
    const double f = s ? std::atof(s) : 1.0;
    return f >= 1.0 ? f : 1.0;
}

inline bool inCi() {
    const char* ci = std::getenv("CI");
    return ci && std::string(ci) == "true";
}

/// True when `program` is on PATH. When it is missing: fails under CI=true (CI installs
/// it), otherwise warns so the caller can skip.
inline bool haveTool(const std::string& program) {
    const bool found = std::system(("command -v " + program + " >/dev/null 2>&1").c_str()) == 0;
    if (!found) {
        if (inCi())
            FAIL("outside tool '" << program << "' is missing under CI (.ci/run must install it)");
        WARN("skipping: outside tool '" << program << "' not installed");
    }
    return found;
}

/// True when the file exists; same CI rule as haveTool.
inline bool haveFile(const std::string& path) {
    const bool found = std::filesystem::exists(path);
    if (!found) {
        if (inCi()) FAIL("file '" << path << "' from an outside package is missing under CI");
        WARN("skipping: '" << path << "' not installed");
    }
    return found;
}

/// Runs a shell command, returns its exit status and captures stdout+stderr.
inline int run(const std::string& command, std::string* output = nullptr) {
    TempDir dir;
    const std::string log = dir.file("out.txt");
    const int status = std::system((command + " >" + log + " 2>&1").c_str());
    if (output) *output = readText(log);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace flowsculpt::test
