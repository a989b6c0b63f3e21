#include "app/SolveCommand.h"

#include "app/Case.h"
#include "app/Figures.h"
#include "app/Pipeline.h"
#include "app/Report.h"
#include "engine/core/Error.h"
#include "engine/core/Progress.h"
#include "engine/geometry/Document.h"
#include "engine/io/SurfaceIO.h"

#include <filesystem>

namespace flowsculpt::app {

namespace fs = std::filesystem;

namespace {

/// Everything `solve` or `run` needs is checked before the first stage runs.
void checkRunnable(const CaseFile& c, const SolveOptions& o, ScreenshotRenderer* screenshots) {
    if (!c.hasDomain)
        throw InputError(c.path, "", "missing [domain] table: solving needs a mesh", "domain");
    if (!c.hasFlow)
        throw InputError(c.path, "", "missing [flow] table (viscosity, boundary conditions)",
                         "flow");
    if (o.fullPipeline && !c.screenshots.empty() && !screenshots)
        throw InputError(c.path, lineRef(c.lineOf("output.screenshot")),
                         "'output.screenshot': this build of flowsculpt has no renderer (built "
                         "without FLOWSCULPT_BUILD_GUI); remove the screenshots or use a build "
                         "with the application",
                         "output.screenshot");
}

}  // namespace

void runSolve(const SolveOptions& o, ScreenshotRenderer* screenshots, Progress* progress) {
    StageTimer timer;
    timer.start("read_case");
    const CaseFile c = readCase(o.caseFile);
    checkRunnable(c, o, screenshots);
    const bool drawsPictures = o.fullPipeline && !c.screenshots.empty();
    if (drawsPictures) screenshots->prepare();

    timer.start("geometry");
    const std::shared_ptr<Document> doc = buildCaseGeometry(c, progress);
    timer.start("mesh");
    const OctreeMesh octree =
        locatedIn(c, [&] { return meshDomain(doc->geometry(), c.mesher, progress); });
    timer.start("setup");
    FlowMesh mesh =
        locatedIn(c, [&] { return buildFlowMesh(octree, doc->geometry(), c.mesher, c.flow); });
    const std::unique_ptr<solver::FlowSolver> flow =
        locatedIn(c, [&] { return makeFlowSolver(std::move(mesh.fv), c.flow); });

    timer.start("solve");
    fs::create_directories(o.outDir);
    const fs::path out(o.outDir);
    solveToConvergence(*flow, o.quiet, progress);

    timer.start("write");
    writeFlowFiles(out, mesh, *flow);
    if (o.fullPipeline) {
        if (c.writeSurface)
            writeStlBinary((out / "surface.stl").string(), doc->geometry().extractSurface());
        writeMeshFiles(out, c.meshFormats, octree, mesh.fluid, progress);
    }
    timer.stop();

    nlohmann::json report = flowReport(*flow, mesh, timer.seconds());
    report["case"] = o.caseFile;
    report["figures"] = toJson(figuresOfMerit(*flow, c.mesher));
    writeJson((out / "report.json").string(), report);
    if (flow->status() == solver::SolverStatus::Diverged)
        throw Error(flow->message() + " (fields of the last iteration written to " + o.outDir +
                    ")");
    if (drawsPictures) screenshots->render(c, *doc, *flow, o.outDir, o.quiet);
}

}  // namespace flowsculpt::app
