// Shared set-ups for the solver tests and benchmarks: boxes meshed by the octree mesher with
// the box faces as patches, and a helper to sample cell fields along lines.
#pragma once

#include "engine/LevelSet.h"
#include "engine/OctreeMesher.h"
#include "solver/FlowSolver.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace flowsculpt::test {

/// A level set far outside any domain: meshes of empty boxes.
inline LevelSet emptyGeometry() {
    Tool t;
    t.shape = ToolShape::Sphere;
    t.radius = 0.1;
    t.center = {1e3, 1e3, 1e3};
    return LevelSet::fromTool(t, 0.05);
}

/// A one-cell-thick slab [x0,x1]x[y0,y1]x[0,dz] with named faces; z faces are symmetry planes.
inline MesherSettings slab(double x0, double x1, double y0, double y1, int nx, int ny, const std::array<std::string, 4>& names) {
    MesherSettings s;
    const double dz = (x1 - x0) / nx;
    s.domain.min = {x0, y0, 0};
    s.domain.max = {x1, y1, dz};
    s.cells = {nx, ny, 1};
    s.levels = 0;
    s.patchNames = {names[0], names[1], names[2], names[3], "front", "back"};
    s.patchTypes = {"patch", "patch", "patch", "patch", "symmetry", "symmetry"};
    return s;
}

inline solver::BoundaryCondition bc(solver::BoundaryType t, Vec3 u = {}) {
    solver::BoundaryCondition b;
    b.type = t;
    if (u != Vec3{}) b.velocity = [u](const Vec3&) { return u; };
    return b;
}

/// Value of a cell field at a point by inverse-distance weighting of the cells within `radius`
/// of it (cell-centred fields on uniform slabs: exact for linear fields on symmetric stencils).
template <typename Get>
double sample(const solver::FvMesh& m, const Vec3& p, double radius, Get get) {
    double w = 0, v = 0;
    for (std::int32_t c = 0; c < m.cellCount; ++c) {
        const Vec3 d = m.centre[std::size_t(c)] - p;
        const double r = std::sqrt(d.x * d.x + d.y * d.y);
        if (r > radius) continue;
        const double wi = 1.0 / (r + 1e-12 * radius);
        w += wi;
        v += wi * get(c);
    }
    return w > 0 ? v / w : std::nan("");
}

/// Bilinear interpolation on a uniform nx x ny slab over [0,1]^2 (cell centres at (i+0.5)/n).
template <typename Get>
double bilinear(int nx, int ny, double x, double y, const solver::FvMesh& m, Get get) {
    // Cells of the slab come in Morton order: index them by their centre.
    static thread_local std::vector<std::int32_t> index;
    static thread_local int cachedNx = 0, cachedNy = 0;
    static thread_local const solver::FvMesh* cachedMesh = nullptr;
    if (cachedMesh != &m || cachedNx != nx || cachedNy != ny || index.size() != std::size_t(nx * ny)) {
        index.assign(std::size_t(nx * ny), -1);
        for (std::int32_t c = 0; c < m.cellCount; ++c) {
            const int i = int(m.centre[std::size_t(c)].x * nx), j = int(m.centre[std::size_t(c)].y * ny);
            index[std::size_t(j * nx + i)] = c;
        }
        cachedMesh = &m;
        cachedNx = nx;
        cachedNy = ny;
    }
    const double fx = std::clamp(x * nx - 0.5, 0.0, nx - 1.0), fy = std::clamp(y * ny - 0.5, 0.0, ny - 1.0);
    const int i = std::min(int(fx), nx - 2), j = std::min(int(fy), ny - 2);
    const double tx = fx - i, ty = fy - j;
    auto at = [&](int a, int b) { return get(index[std::size_t(b * nx + a)]); };
    return (1 - tx) * (1 - ty) * at(i, j) + tx * (1 - ty) * at(i + 1, j) + (1 - tx) * ty * at(i, j + 1) + tx * ty * at(i + 1, j + 1);
}

/// Rows of a CSV file below its header line ('#' lines are comments).
/// The lid-driven cavity's flow settings (Ghia et al. 1982) as a one-cell-thick slab: lid moving
/// at 1 in x, symmetric z faces, the other walls no-slip; Re from the viscosity.
inline solver::FlowSettings cavitySettings(double Re) {
    solver::FlowSettings fs;
    fs.viscosity = 1.0 / Re;
    fs.maxIterations = 6000;
    fs.tolerance = 1e-6;
    fs.boundary["lid"] = bc(solver::BoundaryType::Wall, {1, 0, 0});
    fs.boundary["front"] = bc(solver::BoundaryType::Symmetry);
    fs.boundary["back"] = bc(solver::BoundaryType::Symmetry);
    return fs;
}

inline std::vector<std::vector<std::string>> readCsvRows(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot read " + path);
    std::vector<std::vector<std::string>> rows;
    std::string line;
    bool header = true;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        if (header) { header = false; continue; }
        std::vector<std::string> cells;
        std::stringstream s(line);
        for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
        rows.push_back(cells);
    }
    return rows;
}

/// RMS deviation from Ghia et al. (1982) on the cavity's two centrelines, Re 100 or 400:
/// `velocity(x, y, component)` samples the solution (component 0: u, 1: v). The table's end
/// points are boundary values and are left out, as is the point the data file marks as a
/// probable misprint (Re 400, x = 0.9063).
inline double ghiaRms(const std::string& validationDir, double Re, const std::function<double(double, double, int)>& velocity) {
    const int col = Re == 100 ? 2 : 3;
    double sum = 0;
    int count = 0;
    for (const auto& row : readCsvRows(validationDir + "ghia1982_u_vertical_centerline.csv")) {
        const double y = std::stod(row[1]), ref = std::stod(row[std::size_t(col)]);
        if (y <= 0.0 || y >= 1.0) continue;
        const double d = velocity(0.5, y, 0) - ref;
        sum += d * d;
        ++count;
    }
    for (const auto& row : readCsvRows(validationDir + "ghia1982_v_horizontal_centerline.csv")) {
        const double x = std::stod(row[1]), ref = std::stod(row[std::size_t(col)]);
        if (x <= 0.0 || x >= 1.0) continue;
        if (Re == 400 && std::fabs(x - 0.9063) < 1e-6) continue;
        const double d = velocity(x, 0.5, 1) - ref;
        sum += d * d;
        ++count;
    }
    return std::sqrt(sum / count);
}

}  // namespace flowsculpt::test
