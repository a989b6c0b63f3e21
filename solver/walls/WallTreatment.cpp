#include "solver/walls/WallTreatment.h"

#include "solver/fv/Loops.h"

#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace flowsculpt::solver {

WallTreatment::WallTreatment(const FvMesh& mesh, const CellStencil& stencil,
                             const BoundaryFaces& boundary)
    : mesh_(mesh), stencil_(stencil), boundary_(boundary) {
    const std::size_t nb = mesh_.boundary.size();
    const bool cutCells = mesh_.fluidVolume.size() == std::size_t(mesh_.cellCount);
    struct Near {
        std::int32_t cell;
        Vec3 centre;  // as the wall face's cell sees it (through cyclic translations)
    };
    struct Scratch {
        std::vector<Near> ring;
        std::vector<std::int32_t> mark;  // per cell: the last face whose neighbourhood took it
        std::vector<Vec3> offset;
        std::vector<std::int32_t> neighbour;
        std::vector<double> w;
    };
    // Each face's entries on its own (in parallel; the same on any number of threads), then
    // one list in face order.
    std::vector<std::vector<std::pair<std::int32_t, Vec3>>> entries(nb);
    tbb::enumerable_thread_specific<Scratch> scratch;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 512),
                      [&](const tbb::blocked_range<std::size_t>& range) {
        Scratch& t = scratch.local();
        if (t.mark.empty()) t.mark.assign(std::size_t(mesh_.cellCount), -1);
        std::vector<Near>& ring = t.ring;
        std::vector<std::int32_t>& mark = t.mark;
        std::vector<Vec3>& offset = t.offset;
        std::vector<std::int32_t>& neighbour = t.neighbour;
        std::vector<double>& w = t.w;
        for (std::size_t b = range.begin(); b != range.end(); ++b) {
            const FvMesh::BoundaryFace& bf = mesh_.boundary[b];
            if (boundary_.type[b] != BoundaryType::Wall) continue;
            const std::size_t P = std::size_t(bf.owner);
            const Vec3 atFoot = foot(bf, mesh_.centre[P]);
            const Vec3 along = tangential(bf.wallPoint - atFoot, bf.wallNormal);
            const bool immersed = length(along) > 1e-9 * std::cbrt(mesh_.volume[P]) ||
                                  (cutCells && mesh_.fluidVolume[P] != mesh_.volume[P]);
            if (!immersed) continue;
            // The wall faces of the cells within two faces of P: the cut cells of a wall that
            // runs diagonally to the grid touch only at their corners.
            ring.assign(1, {std::int32_t(P), mesh_.centre[P]});
            mark[P] = std::int32_t(b);
            for (std::size_t first = 0, hop = 0; hop < 2; ++hop) {
                const std::size_t last = ring.size();
                for (std::size_t k = first; k < last; ++k) {
                    const std::size_t c = std::size_t(ring[k].cell);
                    for (std::int64_t e = stencil_.start[c]; e < stencil_.start[c + 1]; ++e) {
                        const std::int32_t other = stencil_.other[std::size_t(e)];
                        if (mark[std::size_t(other)] == std::int32_t(b)) continue;
                        mark[std::size_t(other)] = std::int32_t(b);
                        const std::int32_t entry = stencil_.face[std::size_t(e)];
                        const Vec3& delta = mesh_.internal[CellStencil::faceIndex(entry)].delta;
                        ring.push_back(
                            {other, ring[k].centre + (entry >= 0 ? delta : -1.0 * delta)});
                    }
                }
                first = last;
            }
            offset.clear();
            neighbour.clear();
            for (const Near& near : ring)
                for (std::int32_t j = stencil_.boundaryStart[std::size_t(near.cell)];
                     j < stencil_.boundaryStart[std::size_t(near.cell) + 1]; ++j) {
                    const std::size_t o = std::size_t(stencil_.boundary[std::size_t(j)]);
                    const FvMesh::BoundaryFace& of = mesh_.boundary[o];
                    // Not across an edge (normals 45 degrees apart or more): the wall is not smooth there.
                    if (o == b || boundary_.type[o] != BoundaryType::Wall || of.patch != bf.patch ||
                        dot(of.wallNormal, bf.wallNormal) < 0.7)
                        continue;
                    const Vec3 r = tangential(foot(of, near.centre) - atFoot, bf.wallNormal);
                    if (!(length(r) > 1e-6 * std::cbrt(mesh_.volume[P]))) continue;
                    offset.push_back(r);
                    neighbour.push_back(std::int32_t(o));
                }
            if (offset.empty()) continue;
            // Weighted least squares (w = 1 / |r|^2) for the gradient along the wall, in a basis
            // of its tangent plane. In a slab the depth has no offsets, and neighbours nearly in a
            // line leave the direction across them poorly fixed: the pseudo-inverse drops
            // directions whose eigenvalue is under 1 % of the largest (no gradient along them).
            const Vec3 seed = std::fabs(bf.wallNormal.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
            const Vec3 e1 = normalized(tangential(seed, bf.wallNormal)),
                       e2 = cross(bf.wallNormal, e1);
            double a = 0, c = 0, m = 0;  // [[a, m], [m, c]]
            w.clear();
            for (const Vec3& r : offset) {
                w.push_back(1.0 / dot(r, r));
                const double x = dot(r, e1), y = dot(r, e2);
                a += w.back() * x * x, c += w.back() * y * y, m += w.back() * x * y;
            }
            const double mean = 0.5 * (a + c), spread = std::hypot(0.5 * (a - c), m);
            const double lambda[2] = {mean + spread, mean - spread};
            if (!(lambda[0] > 0)) continue;
            double v[2][2];  // unit eigenvectors
            if (std::fabs(m) > 1e-14 * lambda[0]) {
                const double x = m, y = lambda[0] - a, len = std::hypot(x, y);
                v[0][0] = x / len, v[0][1] = y / len;
            } else if (a >= c) {
                v[0][0] = 1, v[0][1] = 0;
            } else {
                v[0][0] = 0, v[0][1] = 1;
            }
            v[1][0] = -v[0][1], v[1][1] = v[0][0];
            // gradient_k = w_k M^+ r_k
            double inverse[2][2] = {{0, 0}, {0, 0}};
            for (int i = 0; i < 2; ++i) {
                if (!(lambda[i] > 1e-2 * lambda[0])) continue;
                for (int r = 0; r < 2; ++r)
                    for (int q = 0; q < 2; ++q) inverse[r][q] += v[i][r] * v[i][q] / lambda[i];
            }
            for (std::size_t k = 0; k < offset.size(); ++k) {
                const double x = dot(offset[k], e1), y = dot(offset[k], e2);
                entries[b].push_back(
                    {neighbour[k], w[k] * ((inverse[0][0] * x + inverse[0][1] * y) * e1 +
                                           (inverse[1][0] * x + inverse[1][1] * y) * e2)});
            }
        }
    });
    WallGradient& s = gradient_;
    s.start.assign(nb + 1, 0);
    s.face.clear();
    s.gradient.clear();
    for (std::size_t b = 0; b < nb; ++b) {
        s.start[b] = std::int32_t(s.face.size());
        for (const auto& [face, gradient] : entries[b]) {
            s.face.push_back(face);
            s.gradient.push_back(gradient);
        }
    }
    s.start[nb] = std::int32_t(s.face.size());
}

void WallTreatment::footTractions(double nu, const std::vector<double>& wallViscosity,
                                  const std::vector<Vec3>& U, const std::vector<Vec3>& gradP,
                                  std::vector<Vec3>& out) const {
    out.resize(mesh_.boundary.size());
    forFaces(mesh_.boundary.size(), [&](std::size_t b) {
        out[b] = Vec3{0, 0, 0};
        if (boundary_.type[b] != BoundaryType::Wall) return;
        const FvMesh::BoundaryFace& bf = mesh_.boundary[b];
        const std::size_t P = std::size_t(bf.owner);
        const double d = std::max(bf.distance, 1e-30), nuWall = wallViscosity[b];
        out[b] = nuWall / d * tangential(U[P] - boundary_.velocity[b], bf.wallNormal) -
                 (nu / nuWall) * shearCurvature(bf, gradP[P]) / std::max(bf.shearArea, 1e-300);
    });
}

namespace {

/// u+ at y+ = 10^(kFirst + i / kPerDecade), i = 0 .. kPoints - 1: the inner layer's velocity
/// by Simpson's rule on each interval (the integrand is smooth in y+), and ln of the local
/// Reynolds number u+ y+ there (increasing), which uPlus searches.
struct LawOfTheWall {
    static constexpr double kFirst = -3, kPerDecade = 400;
    static constexpr int kPoints = 4001;  // to y+ = 1e7
    std::vector<double> uPlus, logReynolds;

    static double slope(double y) {  // du+/dy+
        return 1 / (1 + WallTreatment::eddyViscosityPlus(y));
    }
    static double yPlusAt(double i) { return std::pow(10.0, kFirst + i / kPerDecade); }

    LawOfTheWall() : uPlus(kPoints), logReynolds(kPoints) {
        uPlus[0] = yPlusAt(0);  // u+ = y+ (nu_t+ ~ y+^4 / 359 there)
        for (int i = 1; i < kPoints; ++i) {
            const double a = yPlusAt(i - 1), b = yPlusAt(i);
            uPlus[std::size_t(i)] = uPlus[std::size_t(i - 1)] +
                                    (b - a) / 6 * (slope(a) + 4 * slope(0.5 * (a + b)) + slope(b));
        }
        for (int i = 0; i < kPoints; ++i)
            logReynolds[std::size_t(i)] = std::log(yPlusAt(i) * uPlus[std::size_t(i)]);
    }
};

const LawOfTheWall& lawOfTheWallTable() {
    static const LawOfTheWall table;
    return table;
}

/// The law without a pressure gradient at a given y+ (linear in ln y+ on the table: within
/// 4e-6 of u+).
double equilibriumUPlus(double yPlus) {
    const LawOfTheWall& law = lawOfTheWallTable();
    const double x = (std::log10(yPlus) - LawOfTheWall::kFirst) * LawOfTheWall::kPerDecade;
    if (x <= 0) return yPlus;
    const int last = LawOfTheWall::kPoints - 1;
    if (x >= last)
        return law.uPlus.back() +
               std::log(yPlus / LawOfTheWall::yPlusAt(last)) / WallTreatment::kKarman;
    const int i = int(x);
    const double w = x - i;
    return (1 - w) * law.uPlus[std::size_t(i)] + w * law.uPlus[std::size_t(i + 1)];
}

/// uPlusWithPressureGradient's table: what the gradient adds to the law without it,
/// u+(y+, beta) - u+(y+, 0), at y+ = 10^(i / kPerDecade) (i = 0 .. kPoints - 1) and
/// beta = kMinBeta + j kBetaStep, by Simpson's rule in ln y from y+ = 1 on; below y+ = 1 the
/// viscous sublayer's beta y+ / 2 (nu_t+ < 1e-5 there). Small and smooth, so bilinear.
struct PressureGradientLaw {
    static constexpr double kPerDecade = 50, kBetaStep = 0.05;
    static constexpr int kPoints = 351;  // to y+ = 1e7
    static constexpr int kBetas =
        int((WallTreatment::kMaxBeta - WallTreatment::kMinBeta) / kBetaStep + 1.5);
    std::vector<double> added;  // [j * kPoints + i]

    static double slope(double y, double stress) {  // tau+ / (1 + nu_t+), nu_t+ of the stress
        const double chi = WallTreatment::kKarman * y * std::sqrt(std::max(stress, 0.0));
        const double c3 = chi * chi * chi, cv1 = 7.1;
        return stress / (1 + chi * c3 / (c3 + cv1 * cv1 * cv1));
    }
    static double integrand(double y, double yPlus, double beta) {  // in ln y
        return y * (slope(y, 1 + beta * y / yPlus) - slope(y, 1));
    }

    PressureGradientLaw() : added(std::size_t(kBetas) * kPoints) {
        for (int j = 0; j < kBetas; ++j) {
            const double beta = WallTreatment::kMinBeta + j * kBetaStep;
            for (int i = 0; i < kPoints; ++i) {
                const double logEnd = std::log(10.0) * i / kPerDecade, yPlus = std::exp(logEnd);
                double u = 0.5 * beta / yPlus;  // y+ < 1: the integral of beta y / y+
                const int n = std::max(2, 2 * int(std::ceil(3 * logEnd)));  // 6 per e-fold
                const double h = logEnd / n;
                for (int k = 0; k < n; ++k) {
                    const double a = k * h;
                    u += h / 6 *
                         (integrand(std::exp(a), yPlus, beta) +
                          4 * integrand(std::exp(a + h / 2), yPlus, beta) +
                          integrand(std::exp(a + h), yPlus, beta));
                }
                added[std::size_t(j * kPoints + i)] = u;
            }
        }
    }
};

const PressureGradientLaw& pressureGradientTable() {
    static const PressureGradientLaw table;
    return table;
}

}  // namespace

double WallTreatment::eddyViscosityPlus(double yPlus) {
    const double chi = kKarman * yPlus, cv1 = 7.1;
    const double c3 = chi * chi * chi;
    return chi * c3 / (c3 + cv1 * cv1 * cv1);
}

double WallTreatment::uPlus(double reynolds) {
    // Re = u+ y+ grows with y+: the table's interval holding ln Re (a binary search), then on
    // it, where u+ is linear in ln y+ (fraction w of the interval), Newton's method on
    // ln y+(w) + ln u+(w) = ln Re from the interpolated w. Called per wall face per
    // iteration, so the search itself uses no transcendental functions.
    if (!(reynolds > 0)) return 0;
    const LawOfTheWall& law = lawOfTheWallTable();
    const double first = LawOfTheWall::yPlusAt(0);
    if (reynolds <= first * first) return std::sqrt(reynolds);  // u+ = y+
    const double lastY = LawOfTheWall::yPlusAt(LawOfTheWall::kPoints - 1);
    const double lastU = law.uPlus.back();
    if (reynolds >= lastY * lastU) {
        // Beyond the table: the log law through its last point, u+ = lastU + ln(y+ / lastY) / kappa.
        double u = lastU;
        for (int i = 0; i < 50; ++i) u = lastU + std::log(reynolds / u / lastY) / kKarman;
        return u;
    }
    const double target = std::log(reynolds);
    const auto above = std::upper_bound(law.logReynolds.begin(), law.logReynolds.end(), target);
    const std::size_t i = std::size_t(std::clamp<std::ptrdiff_t>(
        above - law.logReynolds.begin() - 1, 0, LawOfTheWall::kPoints - 2));
    const double u0 = law.uPlus[i], u1 = law.uPlus[i + 1];
    const double step = std::log(10.0) / LawOfTheWall::kPerDecade;  // ln y+ across an interval
    const double logY0 =
        std::log(10.0) * (LawOfTheWall::kFirst + double(i) / LawOfTheWall::kPerDecade);
    double w = (target - law.logReynolds[i]) / (law.logReynolds[i + 1] - law.logReynolds[i]);
    for (int k = 0; k < 2; ++k) {
        const double u = (1 - w) * u0 + w * u1;
        const double f = logY0 + w * step + std::log(u) - target;
        w -= f / (step + (u1 - u0) / u);
    }
    return (1 - w) * u0 + w * u1;
}

double WallTreatment::uPlusWithPressureGradient(double yPlus, double beta) {
    if (!(yPlus > 0)) return 0;
    beta = std::clamp(beta, kMinBeta, kMaxBeta);
    if (yPlus <= 1) return yPlus * (1 + 0.5 * beta);
    const PressureGradientLaw& law = pressureGradientTable();
    // Bilinear in (log10 y+, beta); beyond the table, the log law's slope sqrt(1 + beta) / kappa.
    const double x = std::log10(yPlus) * PressureGradientLaw::kPerDecade;
    const double yb = (beta - kMinBeta) / PressureGradientLaw::kBetaStep;
    const int last = PressureGradientLaw::kPoints - 1;
    const int i = std::min(int(x), last - 1),
              j = std::min(int(yb), PressureGradientLaw::kBetas - 2);
    const double wx = std::min(x - i, 1.0), wy = yb - j;
    const double* r0 = &law.added[std::size_t(j * PressureGradientLaw::kPoints)];
    const double* r1 = r0 + PressureGradientLaw::kPoints;
    double added =
        (1 - wy) * ((1 - wx) * r0[i] + wx * r0[i + 1]) + wy * ((1 - wx) * r1[i] + wx * r1[i + 1]);
    if (x > last)
        added += (std::sqrt(1 + beta) - 1) *
                 std::log(yPlus / std::pow(10.0, last / PressureGradientLaw::kPerDecade)) / kKarman;
    return equilibriumUPlus(yPlus) + added;
}

double WallTreatment::frictionVelocity(double slip, double distance, double nu, double dpds,
                                       double* stress) {
    if (stress) *stress = 1;
    const double reynolds = slip * distance / nu;
    if (!(reynolds > 1e-12)) return 0;
    const double equilibrium = slip / uPlus(reynolds);
    if (dpds == 0) return equilibrium;
    // g(u_tau) = u_tau u+(u_tau d / nu, d dpds / u_tau^2) - slip; secant steps from the law
    // without the gradient, kept positive.
    auto g = [&](double uTau) {
        return uTau * uPlusWithPressureGradient(uTau * distance / nu,
                                                distance * dpds / (uTau * uTau)) -
               slip;
    };
    double a = equilibrium, b = equilibrium * 1.01, ga = g(a), gb = g(b);
    for (int k = 0; k < 20 && gb != ga; ++k) {
        const double next = std::max(b - gb * (b - a) / (gb - ga), 0.1 * b);
        a = b, ga = gb, b = next, gb = g(b);
        if (std::fabs(b - a) <= 1e-10 * b) break;
    }
    const double uTau = std::isfinite(b) && b > 0 ? b : equilibrium;
    if (stress) *stress = 1 + std::clamp(distance * dpds / (uTau * uTau), kMinBeta, kMaxBeta);
    return uTau;
}

void WallTreatment::lawOfTheWall(double nu, const std::vector<Vec3>& U,
                                 const std::vector<double>& p, const std::vector<Vec3>& gradP,
                                 std::vector<double>& wallViscosity,
                                 std::vector<double>& frictionVelocity,
                                 std::vector<double>& wallStress) const {
    const std::size_t nb = mesh_.boundary.size();
    wallViscosity.resize(nb);
    frictionVelocity.resize(nb);
    wallStress.resize(nb);
    forFaces(nb, [&](std::size_t b) {
        wallViscosity[b] = nu;
        frictionVelocity[b] = 0;
        wallStress[b] = 1;
        if (boundary_.type[b] != BoundaryType::Wall) return;
        const FvMesh::BoundaryFace& bf = mesh_.boundary[b];
        const double d = std::max(bf.distance, 1e-30);
        const std::size_t P = std::size_t(bf.owner);
        const Vec3 along = tangential(U[P] - boundary_.velocity[b], bf.wallNormal);
        const double slip = length(along);
        const double reynolds = slip * d / nu;
        if (!(reynolds > 1e-12)) return;
        Vec3 pressureGradient{0, 0, 0};
        if (p.empty() || gradP.empty()) {
        } else if (movesAlongWall(b)) {
            // A cut cell's own gradient, and its pressure, scatter with the cut (small cells'
            // pressures lie up to a tenth of the dynamic head off their neighbours' on the TMR
            // bump): the gradients of the cell and its neighbours, weighted by fluid volume.
            const bool cut = mesh_.fluidVolume.size() == std::size_t(mesh_.cellCount);
            auto volume = [&](std::size_t c) {
                return cut ? mesh_.fluidVolume[c] : mesh_.volume[c];
            };
            double weight = volume(P);
            pressureGradient = weight * gradP[P];
            for (std::int64_t k = stencil_.start[P]; k < stencil_.start[P + 1]; ++k) {
                const std::size_t o = std::size_t(stencil_.other[std::size_t(k)]);
                pressureGradient += volume(o) * gradP[o];
                weight += volume(o);
            }
            pressureGradient = (1 / std::max(weight, 1e-300)) * pressureGradient;
        } else {
            pressureGradient = gradP[P];
        }
        const double dpds = dot(pressureGradient, along) / slip;
        const double uTau = WallTreatment::frictionVelocity(slip, d, nu, dpds, &wallStress[b]);
        frictionVelocity[b] = uTau;
        wallViscosity[b] = uTau * uTau * d / slip;
    });
}

WallTreatment::TractionChange WallTreatment::change(std::size_t b,
                                                    const std::vector<Vec3>& footTraction) const {
    // Each neighbour's traction is turned with its wall's normal onto b's (the rotation taking
    // n_o to n_b): along a curved wall a uniform shear would otherwise change direction from
    // face to face and show a gradient.
    const FvMesh::BoundaryFace& bf = mesh_.boundary[b];
    const Vec3& nb = bf.wallNormal;
    const Vec3 along = tangential(bf.wallPoint - foot(bf, mesh_.centre[std::size_t(bf.owner)]), nb);
    TractionChange out{Vec3{0, 0, 0}, 0.0};
    double largest = 0;
    for (std::int32_t k = gradient_.start[b]; k < gradient_.start[b + 1]; ++k) {
        const std::size_t o = std::size_t(gradient_.face[std::size_t(k)]);
        const Vec3& no = mesh_.boundary[o].wallNormal;
        const Vec3 turned =
            footTraction[o] -
            (dot(nb, footTraction[o]) / std::max(1 + dot(no, nb), 1e-12)) * (no + nb);
        const Vec3 delta = turned - footTraction[b];
        const Vec3& g = gradient_.gradient[std::size_t(k)];
        out.shift += dot(g, along) * delta;
        out.divergence += dot(g, delta);
        largest = std::max(largest, length(delta));
    }
    // The centroid lies within the neighbours' reach: no more change than they show (bounded,
    // so the explicit term cannot feed on itself).
    out.shift = tangential(out.shift, nb);
    const double size = length(out.shift);
    if (size > largest) out.shift = (largest / size) * out.shift;
    return out;
}

}  // namespace flowsculpt::solver
