// Edit latency without a window (prints figures, asserts nothing): the demo cascade in the
// background flow worker, as the application runs it; then a few edits (a sphere added ahead
// of the leading edge, moved a little each time, as a designer nudges a tool), and for each the
// seconds from the edit to the first updated field, split by stage, with the page faults of the
// process meanwhile (fresh memory) and its heap; after the last one, to
// convergence again (the others follow 3 s apart, while the flow settles).
//   usage: bench_edit_latency [EDITS] [CASE.toml]
//          bench_edit_latency --pipeline N [CASE.toml]   the remesh -> first iteration pipeline run
//          N times in the foreground, with no worker thread (to profile it, e.g. under perf)
#include "app/Case.h"
#include "app/MemoryTuning.h"
#include "app/Pipeline.h"
#include "app/gui/FlowWorker.h"
#include "engine/geometry/Document.h"
#include "engine/geometry/Tool.h"
#include "engine/mesh/OctreeMesher.h"
#include "solver/FlowSolver.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <malloc.h>
#include <string>
#include <sys/resource.h>
#include <thread>

using namespace flowsculpt;

namespace {

/// Page faults of the whole process so far (fresh memory the kernel had to zero and map).
long pageFaults() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_minflt + u.ru_majflt;
}

std::shared_ptr<const gui::FlowSnapshot>
waitFor(const gui::FlowWorker& worker, std::uint64_t version, bool converged, double timeout) {
    const auto start = std::chrono::steady_clock::now();
    const int maxIterations = worker.flowSettings().maxIterations;
    for (;;) {
        auto s = worker.snapshot();
        // Converged, diverged, or out of iterations (a flow that does not converge).
        if (s && s->geometryVersion == version &&
            (!converged || s->status != solver::SolverStatus::Running ||
             s->iteration >= maxIterations))
            return s;
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
            timeout)
            return s;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
}

int runPipeline(int repeats, const std::string& casePath) {
    const app::CaseFile c = app::readCase(casePath);
    const std::shared_ptr<Document> doc = app::buildCaseGeometry(c);
    using Clock = std::chrono::steady_clock;
    auto since = [](Clock::time_point t) {
        return std::chrono::duration<double>(Clock::now() - t).count();
    };
    for (int r = 0; r < repeats; ++r) {
        // The pipeline's stages as the flow worker runs them after an edit.
        const auto t0 = Clock::now();
        auto t = t0;
        const OctreeMesh octree = app::meshDomain(doc->geometry(), c.mesher);
        const double mesh = since(t);
        app::FlowMesh flowMesh =
            app::buildFlowMesh(octree, doc->geometry(), c.mesher, c.flow, false);
        const double fluid = flowMesh.seconds.region, fvMesh = flowMesh.seconds.fvMesh,
                     walls = flowMesh.seconds.wallDistances;
        t = Clock::now();
        const std::unique_ptr<solver::FlowSolver> solver =
            app::makeFlowSolver(std::move(flowMesh.fv), c.flow);
        solver::FlowSolver& flow = *solver;
        const double setup = since(t);
        t = Clock::now();
        flow.iterate();
        const double first = since(t);
        const solver::SolverProfile& p = flow.profile();
        std::printf("  pipeline %d: %.3f s (octree mesh %.3f, fluid region %.3f, FV mesh %.3f, "
                    "wall distances %.3f, solver set-up %.3f, "
                    "first iteration %.3f: gradients %.3f, assembly %.3f, momentum %.3f (%lld "
                    "its), pressure %.3f (AMG %.3f, %lld its)), %d cells\n",
                    r + 1, since(t0), mesh, fluid, fvMesh, walls, setup, first, p.gradients,
                    p.assembly, p.momentum, static_cast<long long>(p.momentumIterations),
                    p.pressure, p.pressurePreconditioner,
                    static_cast<long long>(p.pressureIterations), flow.mesh().cellCount);
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    app::tuneMemory(argv);  // as the application does
    if (argc > 2 && std::string(argv[1]) == "--pipeline")
        return runPipeline(std::atoi(argv[2]), argc > 3 ? argv[3]
                                                        : std::string(FLOWSCULPT_SOURCE_DIR) +
                                                              "/assets/cascade/cascade.toml");
    const int edits = argc > 1 ? std::atoi(argv[1]) : 3;
    const std::string casePath =
        argc > 2 ? argv[2] : std::string(FLOWSCULPT_SOURCE_DIR) + "/assets/cascade/cascade.toml";
    const app::CaseFile c = app::readCase(casePath);
    const std::shared_ptr<Document> docPtr = app::buildCaseGeometry(c);
    Document& doc = *docPtr;
    gui::FlowWorker worker(c.mesher, c.flow);
    worker.publishInterval = 0.05;
    worker.setRunning(true);
    worker.setGeometry(doc.geometry(), doc.version());
    auto first = waitFor(worker, doc.version(), true, 600);
    std::printf("bench_edit_latency: %s, %d cells, %d threads; opened and converged in %.2f s (%d "
                "iterations)\n",
                casePath.c_str(), first ? first->cellCount : 0, gui::FlowWorker::workerThreads(),
                first ? first->secondsSinceGeometry : 0.0, first ? first->iteration : 0);
    double best = 1e300;
    for (int e = 0; e < edits; ++e) {
        Tool sphere;
        sphere.shape = ToolShape::Sphere;
        sphere.operation = ToolOperation::Add;
        sphere.center = {-0.012, 0.004 + 0.001 * e, 0.075};
        sphere.radius = 0.008;
        doc.push(sphere);
        const long faultsBefore = pageFaults();
        worker.setGeometry(doc.geometry(), doc.version());
        auto s = waitFor(worker, doc.version(), false, 600);
        if (!s) return 1;
        const long faults = pageFaults() - faultsBefore;
        const struct mallinfo2 heap = mallinfo2();
        const auto& st = s->stages;
        best = std::min(best, s->secondsSinceGeometry);
        std::printf("  edit %d: first field %.3f s (wait %.3f, octree mesh %.3f, fluid region "
                    "%.3f, FV mesh %.3f, wall distances %.3f, "
                    "solver set-up %.3f, map %.3f, first iteration %.3f: gradients %.3f, assembly "
                    "%.3f, momentum %.3f (%lld its), "
                    "pressure %.3f (%lld its)), %d cells; %ld page faults, heap %.0f MB\n",
                    e + 1, s->secondsSinceGeometry, st.wait, st.mesh, st.region, st.fvMesh,
                    st.wallDistances, st.setup, st.map, st.firstIteration, st.gradients,
                    st.assembly, st.momentum, static_cast<long long>(st.momentumIterations),
                    st.pressure, static_cast<long long>(st.pressureIterations), s->cellCount,
                    faults, double(heap.arena + heap.hblkhd) / 1e6);
        if (e + 1 == edits) {
            auto done = waitFor(worker, doc.version(), true, 600);
            std::printf("          converged again after %.2f s (%d iterations)\n",
                        done->secondsSinceGeometry, done->iteration);
        } else {
            // The next edit comes while the flow is still settling, as when a designer works.
            std::this_thread::sleep_for(std::chrono::seconds(3));
        }
    }
    std::printf("  best edit -> first field: %.3f s\n", best);
    return 0;
}
