#include "app/Pipeline.h"

#include "app/Report.h"
#include "engine/core/AtomicFile.h"
#include "engine/core/Error.h"
#include "engine/core/Progress.h"
#include "engine/geometry/Document.h"
#include "engine/io/MeshIO.h"
#include "engine/io/PolyDataIO.h"
#include "solver/SolverMemory.h"
#include "solver/walls/ImmersedWall.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

namespace flowsculpt::app {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {
double secondsSince(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}
nlohmann::json toJson(const Vec3& v) { return {v.x, v.y, v.z}; }

bool turbulent(const solver::FlowSolver& flow) {
    return flow.settings().model != solver::Turbulence::Laminar;
}

/// The turbulence residuals by the names of the model's variables (none in laminar flow).
std::vector<std::pair<std::string, double>> turbulenceResiduals(const solver::FlowSolver& flow,
                                                                const solver::Residuals& r) {
    switch (flow.settings().model) {
    case solver::Turbulence::SpalartAllmaras: return {{"nuTilda", r.nuTilda}};
    case solver::Turbulence::KOmegaSST: return {{"k", r.k}, {"omega", r.omega}};
    case solver::Turbulence::Laminar: break;
    }
    return {};
}

}  // namespace

std::shared_ptr<Document> buildCaseGeometry(const CaseFile& c, Progress* progress) {
    auto doc = std::make_shared<Document>();
    doc->baseDirectory = c.directory;
    if (c.hasGeometry) {
        doc->loadBase(c.surface, caseVoxel(c), progress);
    } else {
        const double voxel = caseVoxel(c);
        if (!(voxel > 0))
            throw InputError(c.path, "", "a case without [geometry] needs a [domain] table");
        doc->setBase(LevelSet::withoutSolid(voxel));
    }
    doc->pushAll(std::vector<Edit>(c.tools.begin(), c.tools.end()), progress);
    return doc;
}

OctreeMesh meshDomain(const LevelSet& geometry, const MesherSettings& mesher, Progress* progress) {
    return buildOctreeMesh(geometry, mesher, progress);
}

FlowMesh buildFlowMesh(const OctreeMesh& octree, const LevelSet& geometry,
                       const MesherSettings& mesher, const solver::FlowSettings& flow,
                       bool forExport) {
    const solver::Turbulence model = flow.model;
    FlowMesh m;
    auto t = Clock::now();
    m.fluid = fluidRegion(octree, forExport ? &m.fluidFields : nullptr);
    if (m.fluid.cellCount == 0)
        throw ConfigError("domain",
                          "the mesh has no fluid cells (is the domain inside the solid?)");
    m.seconds.region = secondsSince(t);
    solver::checkSolverMemory(m.fluid.cellCount, m.fluid.faceCount(), flow);
    t = Clock::now();
    m.fv = solver::buildFvMesh(m.fluid);
    if (!forExport) m.fluid = VolumeMesh{};
    m.seconds.fvMesh = secondsSince(t);
    t = Clock::now();
    m.immersedWallFaces = solver::applyImmersedWallDistances(
        m.fv, "wall", geometry, periodicShifts(mesher),
        model == solver::Turbulence::Laminar ? solver::kNearestLaminarWall
                                             : solver::kNearestTurbulentWall);
    m.seconds.wallDistances = secondsSince(t);
    return m;
}

std::unique_ptr<solver::FlowSolver> makeFlowSolver(solver::FvMesh mesh,
                                                   const solver::FlowSettings& flow) {
    return std::make_unique<solver::FlowSolver>(std::move(mesh), flow);
}

solver::SolverStatus solveToConvergence(solver::FlowSolver& flow, bool quiet, Progress* progress) {
    auto lastPrint = Clock::now();
    const auto solveStart = lastPrint;
    const int maxIterations = flow.settings().maxIterations;
    const solver::SolverStatus status = flow.solve([&](int it, const solver::Residuals& r) {
        const auto now = Clock::now();
        if (!quiet && (now - lastPrint > std::chrono::milliseconds(250) || it == 1)) {
            lastPrint = now;
            const double rate = it / std::max(1e-9, secondsSince(solveStart));
            std::string turbulence;
            for (const auto& [name, value] : turbulenceResiduals(flow, r)) {
                char part[48];
                std::snprintf(part, sizeof part, "  %s %.2e", name.c_str(), value);
                turbulence += part;
            }
            std::fprintf(stderr,
                         "\riteration %6d  Ux %.2e  Uy %.2e  Uz %.2e  continuity %.2e%s  (%.1f "
                         "it/s)   ",
                         it, r.ux, r.uy, r.uz, r.continuity, turbulence.c_str(), rate);
            std::fflush(stderr);
        }
        progress::update(progress, double(it) / double(maxIterations));
        return !(progress && progress->cancelled());
    });
    if (!quiet) std::fputc('\n', stderr);
    progress::checkCancelled(progress);  // an interrupted solve writes nothing
    return status;
}

void writeMeshFiles(const fs::path& dir, const std::vector<std::string>& formats,
                    const OctreeMesh& octree, const VolumeMesh& region, Progress* progress) {
    fs::create_directories(dir);
    for (const std::string& f : formats) {
        progress::checkCancelled(progress);
        if (f == "vtu") {
            progress::stage(progress, "write mesh.vtu");
            writeVtu((dir / "mesh.vtu").string(), octree.mesh, octree.cellFields());
        } else if (f == "openfoam") {
            progress::stage(progress, "write openfoam/constant/polyMesh");
            writeOpenFoam((dir / "openfoam" / "constant" / "polyMesh").string(), region);
            writeOpenFoamSystemFiles((dir / "openfoam").string());
        } else if (f == "fluent") {
            progress::stage(progress, "write mesh.msh");
            writeFluent((dir / "mesh.msh").string(), region);
        } else {
            throw ConfigError("output.mesh",
                              "unknown mesh format '" + f + "' (expected vtu, openfoam, fluent)");
        }
    }
}

void writeFlowFiles(const fs::path& dir, const FlowMesh& mesh, const solver::FlowSolver& flow) {
    fs::create_directories(dir);
    std::vector<CellField> fields = mesh.fluidFields;
    CellField U{"U", 3, {}}, p{"p", 1, {}};
    for (const Vec3& u : flow.velocity()) U.values.insert(U.values.end(), {u.x, u.y, u.z});
    for (double v : flow.pressure()) p.values.push_back(v);
    fields.push_back(U);
    fields.push_back(p);
    if (turbulent(flow)) {
        fields.push_back({"nut", 1, flow.turbulentViscosity()});
        for (const solver::NamedField& v : flow.turbulenceVariables())
            fields.push_back({v.name, 1, *v.values});
        fields.push_back({"wall_distance", 1, flow.wallDistance()});
    }
    writeVtu((dir / "fields.vtu").string(), mesh.fluid, fields);
    writeWallFiles(dir, mesh, flow);
    writeFileAtomically(
        (dir / "fields.pvd").string(),
        [&](std::ostream& s) {
        s << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
             "byte_order=\"LittleEndian\">\n  <Collection>\n"
          << "    <DataSet timestep=\"" << flow.iteration()
          << "\" group=\"\" part=\"0\" file=\"fields.vtu\"/>\n  </Collection>\n</VTKFile>\n";
        },
        false);
    writeFileAtomically(
        (dir / "residuals.csv").string(),
        [&](std::ostream& s) {
        s << "iteration,Ux,Uy,Uz,continuity";
        for (const auto& [name, value] : turbulenceResiduals(flow, {})) s << ',' << name;
        s << '\n';
        s.precision(6);
        int i = 0;
        for (const solver::Residuals& r : flow.history()) {
            s << ++i << ',' << r.ux << ',' << r.uy << ',' << r.uz << ',' << r.continuity;
            for (const auto& [name, value] : turbulenceResiduals(flow, r)) s << ',' << value;
            s << '\n';
        }
        },
        false);
}

void writeWallFiles(const fs::path& dir, const FlowMesh& mesh, const solver::FlowSolver& flow) {
    const solver::FvMesh& fv = flow.mesh();
    const std::vector<solver::WallFaceState> states = flow.wallFaceStates();
    // The patches that have wall faces, in patch order: walls.vtp's patch indices.
    std::vector<char> hasWall(fv.patches.size(), 0);
    for (const solver::WallFaceState& w : states)
        hasWall[std::size_t(fv.boundary[std::size_t(w.face)].patch)] = 1;
    std::vector<int> wallIndex(fv.patches.size(), -1);
    StringField names{"patch_names", {}};
    for (std::size_t p = 0; p < fv.patches.size(); ++p)
        if (hasWall[p]) {
            wallIndex[p] = int(names.values.size());
            names.values.push_back(fv.patches[p].name);
        }
    PolygonSet polygons;
    std::vector<std::int32_t> pointIndex(mesh.fluid.points.size(), -1);
    CellField shear{"wall_shear", 3, {}}, yPlus{"y_plus", 1, {}}, pressure{"p", 1, {}};
    IntegerCellField patch{"patch", {}};
    for (const solver::WallFaceState& w : states) {
        const auto& bf = fv.boundary[std::size_t(w.face)];
        const std::int32_t* q = mesh.fluid.face(bf.meshFace);
        for (int i = 0, n = mesh.fluid.facePointCount(bf.meshFace); i < n; ++i) {
            std::int32_t& to = pointIndex[std::size_t(q[i])];
            if (to < 0) {
                to = std::int32_t(polygons.points.size());
                polygons.points.push_back(mesh.fluid.points[std::size_t(q[i])]);
            }
            polygons.connectivity.push_back(to);
        }
        polygons.offsets.push_back(std::int64_t(polygons.connectivity.size()));
        shear.values.insert(shear.values.end(), {w.shear.x, w.shear.y, w.shear.z});
        yPlus.values.push_back(w.yPlus);
        pressure.values.push_back(w.pressure);
        patch.values.push_back(wallIndex[std::size_t(bf.patch)]);
    }
    writeVtp((dir / "walls.vtp").string(), polygons, {shear, yPlus, pressure}, {patch}, {names});
}

nlohmann::json flowReport(const solver::FlowSolver& flow, const FlowMesh& mesh,
                          const nlohmann::json& seconds) {
    nlohmann::json report;
    report["iterations"] = flow.iteration();
    report["status"] = solver::statusName(flow.status());
    report["converged"] = flow.status() == solver::SolverStatus::Converged;
    if (!flow.message().empty()) report["message"] = flow.message();
    const solver::Residuals& r = flow.residuals();
    report["residuals"] = {{"Ux", r.ux}, {"Uy", r.uy}, {"Uz", r.uz}, {"continuity", r.continuity}};
    for (const auto& [name, value] : turbulenceResiduals(flow, r))
        report["residuals"][name] = value;
    report["model"] = solver::toString(flow.settings().model);
    if (turbulent(flow)) {
        // What each inlet brings in, and whether it was the defaults.
        nlohmann::json inlets = nlohmann::json::object();
        for (const auto& [name, bc] : flow.settings().boundary) {
            if (bc.type != solver::BoundaryType::VelocityInlet) continue;
            const solver::InletTurbulence& t = bc.turbulence;
            nlohmann::json j;
            if (t.nuTilda >= 0) j["nu_tilda"] = t.nuTilda;
            if (t.k >= 0) j["k"] = t.k;
            if (t.omega >= 0) j["omega"] = t.omega;
            if (t.nuTilda < 0 && t.k < 0)
                j.update(
                    {{"turbulence_intensity", t.intensity}, {"viscosity_ratio", t.viscosityRatio}});
            j["defaults"] = t.defaulted;
            if (t.defaulted)
                j["note"] = "no turbulence keys given: the defaults (1 % intensity, viscosity "
                            "ratio 10) were used";
            inlets[name] = j;
        }
        report["inlet_turbulence"] = inlets;
    }
    nlohmann::json forces = nlohmann::json::object(), patches = nlohmann::json::object();
    Vec3 total;
    for (const solver::PatchFlow& pf : flow.patchFlows()) {
        const Vec3 f = pf.pressureForce + pf.viscousForce;
        forces[pf.name] = {{"total", toJson(f)},
                           {"pressure", toJson(pf.pressureForce)},
                           {"viscous", toJson(pf.viscousForce)}};
        patches[pf.name] = {
            {"mass_flow", pf.massFlow}, {"mean_pressure", pf.meanPressure}, {"area", pf.area}};
        if (pf.massFlow != 0)
            patches[pf.name].update(
                {{"mass_averaged_velocity", toJson(pf.massAveragedVelocity)},
                 {"mass_averaged_total_pressure", pf.massAveragedTotalPressure}});
        if (pf.name == "wall") total = f;  // the immersed geometry
    }
    forces["total"] = toJson(total);
    report["forces"] = forces;
    report["patches"] = patches;
    // y+ per wall patch (area-weighted mean), beside the forces.
    {
        const solver::FvMesh& fv = flow.mesh();
        struct Range {
            double min = 1e300, max = 0, sum = 0, area = 0;
        };
        std::map<int, Range> ranges;
        for (const solver::WallFaceState& w : flow.wallFaceStates()) {
            const auto& bf = fv.boundary[std::size_t(w.face)];
            Range& range = ranges[bf.patch];
            const double a = length(bf.area);
            range.min = std::min(range.min, w.yPlus);
            range.max = std::max(range.max, w.yPlus);
            range.sum += a * w.yPlus;
            range.area += a;
        }
        nlohmann::json yPlus = nlohmann::json::object();
        for (const auto& [patch, range] : ranges)
            if (patch >= 0 && range.area > 0)
                yPlus[fv.patches[std::size_t(patch)].name] = {
                    {"min", range.min}, {"mean", range.sum / range.area}, {"max", range.max}};
        report["y_plus"] = yPlus;
    }
    report["cells"] = mesh.fluid.cellCount;
    report["immersed_wall_faces"] = mesh.immersedWallFaces;
    report["seconds"] = seconds;
    const double solveSeconds = seconds.value("solve", 0.0);
    report["seconds_per_iteration"] = flow.iteration() ? solveSeconds / flow.iteration() : 0.0;
    const solver::SolverProfile& prof = flow.profile();
    report["solver_profile"] = {{"seconds",
                                 {{"gradients", prof.gradients},
                                  {"assembly", prof.assembly},
                                  {"momentum", prof.momentum},
                                  {"pressure", prof.pressure},
                                  {"pressure_preconditioner", prof.pressurePreconditioner}}},
                                {"momentum_iterations", prof.momentumIterations},
                                {"pressure_iterations", prof.pressureIterations}};
    return report;
}

nlohmann::json meshReport(const OctreeMesh& octree) {
    nlohmann::json report;
    report["cells"] = {{"total", octree.mesh.cellCount},
                       {"fluid", octree.fluidCells},
                       {"solid", octree.solidCells},
                       {"cut", octree.cutCells}};
    report["cells_per_level"] = octree.cellsPerLevel;
    report["faces"] = octree.mesh.faceCount();
    report["internal_faces"] = octree.mesh.internalFaceCount();
    report["points"] = octree.mesh.pointCount();
    nlohmann::json voids = nlohmann::json::array();
    for (const VoidRegion& v : octree.voids)
        voids.push_back({{"cells", v.cells}, {"volume", v.volume}, {"point", toJson(v.point)}});
    report["voids"] = voids;
    report["memory_bytes"] = octree.memoryEstimateBytes;
    nlohmann::json patches = nlohmann::json::array();
    for (const BoundaryPatch& p : octree.mesh.patches)
        patches.push_back({{"name", p.name}, {"type", p.type}, {"faces", p.size}});
    report["patches"] = patches;
    return report;
}

}  // namespace flowsculpt::app
