// FlowSculpt — the `flowsculpt` executable: the GUI and the headless subcommands.

#include "app/ConsoleProgress.h"
#include "app/MemoryTuning.h"
#include "app/MeshCommand.h"
#include "app/MorphCommand.h"
#include "app/SculptCommand.h"
#include "app/SolveCommand.h"
#include "engine/core/Error.h"

#ifdef FLOWSCULPT_HAVE_GUI
#include "app/gui/GuiApp.h"
#include "app/gui/Pictures.h"
#endif

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <csignal>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>

int main(int argc, char** argv) {
    using namespace flowsculpt;
    app::tuneMemory(argv);
    CLI::App cli{"FlowSculpt: sculpt turbomachinery geometry and see the flow respond"};
    cli.require_subcommand(0, 1);
    bool quiet = false;
    cli.add_flag("-q,--quiet", quiet, "no progress output");
    int threads = 0;
    cli.add_option("--threads", threads, "threads for the parallel loops (default: every core)")
        ->check(CLI::Range(1, 4096));

    app::SculptOptions sculpt;
    CLI::App* sculptCmd =
        cli.add_subcommand("sculpt", "build the level set of a surface, apply tools, export");
    sculptCmd->add_option("--geometry", sculpt.geometry, "surface file (STL/OBJ, optionally .gz)")
        ->required();
    sculptCmd->add_option("--tools", sculpt.tools,
                          "tool file: the paper's legacy format or TOML [[tool]] tables");
    sculptCmd
        ->add_option("--voxel", sculpt.voxel, "voxel size (default: 1/256 of the largest extent)")
        ->check(CLI::PositiveNumber);
    sculptCmd
        ->add_option("--adaptivity", sculpt.adaptivity,
                     "surface extraction adaptivity, 0 (uniform) to 1")
        ->check(CLI::Range(0.0, 1.0));
    sculptCmd->add_option("--out", sculpt.outDir, "output folder")->required();

    app::MeshOptions meshOpts;
    std::string formats = "vtu,openfoam,fluent";
    CLI::App* meshCmd = cli.add_subcommand(
        "mesh", "octree cut-Cartesian mesh of a case; VTU, OpenFOAM and Fluent output");
    meshCmd->add_option("case", meshOpts.caseFile, "case file (TOML)")->required();
    meshCmd->add_option("--out", meshOpts.outDir, "output folder")->required();
    meshCmd->add_option("--format", formats, "comma-separated: vtu, openfoam, fluent");
    meshCmd->add_flag("--snap", meshOpts.snap,
                      "move the fluid export's wall nodes onto the surface and repair the cells "
                      "(morph optimiser)");
    meshCmd->add_option(
        "--region", meshOpts.region,
        "fluid (default; walls become patch 'wall') or all (fluid and solid zones)");

    app::SolveOptions solveOpts;
    CLI::App* solveCmd = cli.add_subcommand(
        "solve", "mesh a case and solve the flow; fields.vtu, residuals.csv, report.json");
    solveCmd->add_option("case", solveOpts.caseFile, "case file (TOML)")->required();
    solveCmd->add_option("--out", solveOpts.outDir, "output folder")->required();
    app::SolveOptions runOpts;
    runOpts.fullPipeline = true;
    CLI::App* runCmd = cli.add_subcommand(
        "run", "the whole pipeline: sculpt, mesh, solve, exports and [output] screenshots");
    runCmd->add_option("case", runOpts.caseFile, "case file (TOML)")->required();
    runCmd->add_option("--out", runOpts.outDir, "output folder")->required();

    // morph: flag | apply | quality
    app::MorphOptions morphOpts;
    std::string morphWalls, morphFormats, morphMoving;
    bool noOptimise = false;
    CLI::App* morphCmd = cli.add_subcommand(
        "morph", "morph a hex/prism mesh from another code: FFD, layers, springs, quality repair");
    morphCmd->require_subcommand(1);
    CLI::App* flagCmd = morphCmd->add_subcommand(
        "flag", "first run: flag the viscous layers, write the pointer file next to the mesh");
    flagCmd->add_option("mesh", morphOpts.mesh, "mesh (.msh, .vtu or a polyMesh/case folder)")
        ->required();
    flagCmd->add_option("--walls", morphWalls, "wall patches, comma-separated")->required();
    flagCmd->add_option("--levels", morphOpts.levels, "layer levels to flag (the wall is level 1)")
        ->check(CLI::Range(1, 1000));
    flagCmd->add_option("--out", morphOpts.outDir, "optional folder for report.json");
    CLI::App* applyCmd = morphCmd->add_subcommand(
        "apply", "second run: morph with an FFD box and repair the quality");
    applyCmd->add_option("mesh", morphOpts.mesh, "mesh (.msh, .vtu or a polyMesh/case folder)")
        ->required();
    applyCmd->add_option("--ffd", morphOpts.ffd, "FFD file (TOML)")->required();
    applyCmd->add_option("--stack", morphOpts.stack, "K meshes with the displacements scaled k/K")
        ->check(CLI::Range(1, 1000));
    applyCmd->add_option(
        "--walls", morphWalls,
        "wall patches the FFD moves (default: the FFD file's or the pointer file's)");
    applyCmd->add_option("--moving", morphMoving,
                         "other patches that move with the FFD, comma-separated");
    applyCmd
        ->add_option("--levels", morphOpts.levels,
                     "layer levels when flagging now (no pointer file)")
        ->check(CLI::Range(1, 1000));
    applyCmd->add_option(
        "--format", morphFormats,
        "output formats, comma-separated: vtu, openfoam, fluent (default: the input's)");
    applyCmd->add_flag("--no-optimise", noOptimise, "skip the quality optimiser");
    applyCmd->add_option("--seed", morphOpts.seed, "optimiser seed");
    applyCmd
        ->add_option("--stiffness-exponent", morphOpts.stiffnessExponent,
                     "spring stiffness = length^-p (1: Batina's springs)")
        ->check(CLI::Range(0.0, 4.0));
    applyCmd
        ->add_option("--torsion", morphOpts.torsion,
                     "torsional springs on the face corners (Farhat 1998), weight against the edge "
                     "springs; 0: off")
        ->check(CLI::Range(0.0, 1e6));
    applyCmd
        ->add_option("--skewness-passes", morphOpts.skewnessPasses,
                     "after the optimiser, passes that lower the worst face skewness without a "
                     "worse ΔRPI or non-orthogonality; 0: off")
        ->check(CLI::Range(0, 1000));
    applyCmd
        ->add_option("--non-orthogonality-passes", morphOpts.nonOrthogonalityPasses,
                     "then passes that lower the worst non-orthogonality without a worse ΔRPI or "
                     "skewness; 0: off")
        ->check(CLI::Range(0, 1000));
    applyCmd
        ->add_option("--warpage-allowance", morphOpts.warpageAllowanceDeg,
                     "degrees: those passes may warp quad faces up to this, or the mesh's worst "
                     "warpage where larger")
        ->check(CLI::Range(0.0, 90.0));
    applyCmd
        ->add_option("--spring-steps", morphOpts.springSteps,
                     "apply the displacement in this many increments, the stiffness from the "
                     "current mesh each time")
        ->check(CLI::Range(1, 1000));
    applyCmd->add_option("--optimise-seconds", morphOpts.optimiseSeconds,
                         "time limit of the tabu search (the best state so far is kept)");
    applyCmd->add_option("--out", morphOpts.outDir, "output folder")->required();
    CLI::App* qualityCmd = morphCmd->add_subcommand(
        "quality", "quality metrics of a mesh (against its original with --reference)");
    qualityCmd->add_option("mesh", morphOpts.mesh, "mesh")->required();
    qualityCmd->add_option("--reference", morphOpts.reference,
                           "the original mesh (same topology): ΔRPI");
    qualityCmd->add_option("--out", morphOpts.outDir,
                           "optional folder for report.json and quality.vtu");

    std::string convertIn, convertOut;
    CLI::App* convertCmd = cli.add_subcommand(
        "convert", "convert a volume mesh between VTU, OpenFOAM polyMesh and Fluent .msh");
    convertCmd->add_option("in", convertIn, "input mesh (.vtu, .msh or a polyMesh/case folder)")
        ->required();
    convertCmd
        ->add_option("out", convertOut,
                     "output mesh (format from the name: .vtu, .msh, or a folder)")
        ->required();

#ifdef FLOWSCULPT_HAVE_GUI
    gui::GuiOptions guiOpts;
    std::string guiSize = "1280x720";
    CLI::App* guiCmd =
        cli.add_subcommand("gui", "the interactive application (also: no subcommand at all)");
    guiCmd->add_option("file", guiOpts.file, "surface, case or project to open");
    guiCmd->add_option("--script", guiOpts.script,
                       "replay a script of input events and checks, then exit");
    guiCmd->add_option("--size", guiSize, "window size WxH");

    gui::RenderOptions renderOpts;
    std::string renderSize = "1280x720";
    CLI::App* renderCmd = cli.add_subcommand(
        "render", "render a surface, case or project to PNG without a display (EGL)");
    renderCmd->add_option("file", renderOpts.file, "surface, case or project")->required();
    renderCmd->add_option("--view", renderOpts.view, "iso, x, y or z")
        ->check(CLI::IsMember({"iso", "x", "y", "z"}));
    renderCmd->add_option("--size", renderSize, "image size WxH");
    renderCmd->add_option("-o,--output", renderOpts.output, "PNG file")->required();
    renderCmd->add_flag("--colour-by-distance", renderOpts.colourByField,
                        "colour by the distance to the original surface");
    renderCmd->add_flag("--wireframe", renderOpts.wireframe, "draw the triangle edges");
    renderCmd->add_option("--slice", renderOpts.slice,
                          "slice plane, e.g. z@0.5 (axis and fraction of the box)");
    renderCmd->add_flag("--clip", renderOpts.clip, "cut the surface away beyond the slice plane");
#endif

    try {
        cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return cli.exit(e);
    }

    try {
        // Benchmarks compare at equal thread counts; the default is every core.
        std::unique_ptr<tbb::global_control> threadLimit;
        if (threads > 0)
            threadLimit = std::make_unique<tbb::global_control>(
                tbb::global_control::max_allowed_parallelism, std::size_t(threads));
        app::ConsoleProgress progress(quiet);
        const bool gui =
#ifdef FLOWSCULPT_HAVE_GUI
            guiCmd->parsed() || cli.get_subcommands().empty();
#else
            false;
#endif
        if (!gui) app::installInterruptHandlers();
        // A signal that came too late for any stage to see it (a command without long stages,
        // or one that had finished): its outputs are whole, and the status still says so.
        auto finished = [] {
            const int signal = app::interruptSignal();
            if (signal == 0) return 0;
            std::fprintf(stderr, "flowsculpt: interrupted by %s after the outputs were written\n",
                         signal == SIGTERM ? "SIGTERM" : "SIGINT");
            return 128 + signal;
        };
        if (sculptCmd->parsed()) {
            app::runSculpt(sculpt, &progress);
            progress.finish();
            std::printf("wrote %s/surface.stl, geometry.vdb, report.json\n", sculpt.outDir.c_str());
            return finished();
        }
        if (meshCmd->parsed()) {
            meshOpts.formats.clear();
            std::size_t start = 0;
            while (start <= formats.size()) {
                const std::size_t comma = formats.find(',', start);
                const std::string f = formats.substr(
                    start, comma == std::string::npos ? std::string::npos : comma - start);
                if (!f.empty()) meshOpts.formats.push_back(f);
                if (comma == std::string::npos) break;
                start = comma + 1;
            }
            app::runMesh(meshOpts, &progress);
            progress.finish();
            if (!quiet) std::printf("wrote %s/report.json\n", meshOpts.outDir.c_str());
            return finished();
        }
        if (solveCmd->parsed() || runCmd->parsed()) {
            app::SolveOptions& so = solveCmd->parsed() ? solveOpts : runOpts;
            so.quiet = quiet;
            // The screenshots of `run` need the application's renderer; a build without it has
            // none, and runSolve refuses a case that asks for them before any work.
#ifdef FLOWSCULPT_HAVE_GUI
            gui::HeadlessScreenshots screenshots;
            app::ScreenshotRenderer* renderer = &screenshots;
#else
            app::ScreenshotRenderer* renderer = nullptr;
#endif
            app::runSolve(so, renderer, &progress);
            progress.finish();
            if (!quiet) std::printf("wrote %s/report.json\n", so.outDir.c_str());
            return finished();
        }
        if (morphCmd->parsed()) {
            auto split = [](const std::string& text) {
                std::vector<std::string> out;
                std::size_t start = 0;
                while (start <= text.size()) {
                    const std::size_t comma = text.find(',', start);
                    const std::string f = text.substr(
                        start, comma == std::string::npos ? std::string::npos : comma - start);
                    if (!f.empty()) out.push_back(f);
                    if (comma == std::string::npos) break;
                    start = comma + 1;
                }
                return out;
            };
            morphOpts.walls = split(morphWalls);
            morphOpts.moving = split(morphMoving);
            morphOpts.formats = split(morphFormats);
            morphOpts.optimise = !noOptimise;
            morphOpts.quiet = quiet;
            if (flagCmd->parsed())
                app::runMorphFlag(morphOpts);
            else if (applyCmd->parsed()) {
                app::runMorphApply(morphOpts);
                if (!quiet) std::printf("wrote %s/report.json\n", morphOpts.outDir.c_str());
            } else
                app::runMorphQuality(morphOpts);
            return finished();
        }
        if (convertCmd->parsed()) {
            app::runConvert(convertIn, convertOut);
            std::printf("wrote %s\n", convertOut.c_str());
            return finished();
        }
#ifdef FLOWSCULPT_HAVE_GUI
        auto parseSize = [](const std::string& text, int& w, int& h) {
            if (std::sscanf(text.c_str(), "%dx%d", &w, &h) != 2 || w < 16 || h < 16)
                throw ConfigError("--size must look like 1280x720, got '" + text + "'");
        };
        if (renderCmd->parsed()) {
            parseSize(renderSize, renderOpts.width, renderOpts.height);
            gui::renderHeadless(renderOpts);
            if (!quiet) std::printf("wrote %s\n", renderOpts.output.c_str());
            return finished();
        }
        if (guiCmd->parsed() || cli.get_subcommands().empty()) {
            parseSize(guiSize, guiOpts.width, guiOpts.height);
            return gui::runGui(guiOpts);
        }
#endif
        std::fputs(cli.help().c_str(), stdout);
        return 0;
    } catch (const CancelledError&) {
        const int signal = app::interruptSignal();
        std::fprintf(stderr,
                     "\nflowsculpt: interrupted by %s; no output file was left half-written\n",
                     signal == SIGTERM ? "SIGTERM" : "SIGINT");
        return 128 + (signal != 0 ? signal : SIGINT);
    } catch (const Error& e) {
        std::fprintf(stderr, "\nflowsculpt: error: %s\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "\nflowsculpt: internal error: %s\n", e.what());
        return 2;
    }
}
