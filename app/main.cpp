// FlowSculpt — the `flowsculpt` executable: the GUI and the headless subcommands.

#include "app/ConsoleProgress.h"
#include "app/SculptCommand.h"
#include "engine/Error.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <unistd.h>
#include <exception>

namespace {
/// Large meshes allocate gigabytes of fresh pages; with transparent huge pages the kernel
/// zeroes and maps them in 2 MiB steps instead of 4 KiB ones (the mesher runs about twice
/// as fast here). glibc enables that only through GLIBC_TUNABLES at start-up, so set it and
/// re-execute once.
void enableHugePages(char** argv) {
    if (std::getenv("GLIBC_TUNABLES") || std::getenv("FLOWSCULPT_NO_HUGEPAGES")) return;
    ::setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=1", 1);
    ::execv("/proc/self/exe", argv);  // returns only on failure: carry on without
}
}  // namespace

int main(int argc, char** argv) {
    using namespace flowsculpt;
    enableHugePages(argv);
    CLI::App cli{"FlowSculpt: sculpt turbomachinery geometry and see the flow respond"};
    cli.require_subcommand(0, 1);
    bool quiet = false;
    cli.add_flag("-q,--quiet", quiet, "no progress output");

    app::SculptOptions sculpt;
    CLI::App* sculptCmd = cli.add_subcommand("sculpt", "build the level set of a surface, apply tools, export");
    sculptCmd->add_option("--geometry", sculpt.geometry, "surface file (STL/OBJ, optionally .gz)")->required();
    sculptCmd->add_option("--tools", sculpt.tools, "tool file: the paper's legacy format or TOML [[tool]] tables");
    sculptCmd->add_option("--voxel", sculpt.voxel, "voxel size (default: 1/256 of the largest extent)")
        ->check(CLI::PositiveNumber);
    sculptCmd->add_option("--adaptivity", sculpt.adaptivity, "surface extraction adaptivity, 0 (uniform) to 1")
        ->check(CLI::Range(0.0, 1.0));
    sculptCmd->add_option("--out", sculpt.outDir, "output folder")->required();

    try {
        cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return cli.exit(e);
    }

    try {
        app::ConsoleProgress progress(quiet);
        if (sculptCmd->parsed()) {
            app::runSculpt(sculpt, &progress);
            progress.finish();
            std::printf("wrote %s/surface.stl, geometry.vdb, report.json\n", sculpt.outDir.c_str());
            return 0;
        }
        std::fputs(cli.help().c_str(), stdout);
        return 0;
    } catch (const Error& e) {
        std::fprintf(stderr, "\nflowsculpt: error: %s\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "\nflowsculpt: internal error: %s\n", e.what());
        return 2;
    }
}
