// FlowSculpt solver — the loops the kernels run in: over cells and over faces, in parallel
// blocks (TBB), and the small vector helpers the kernels share.
#pragma once

#include "engine/core/Vec3.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <cstdint>

namespace flowsculpt::solver {

/// f(cell) for every cell, in parallel blocks of 2048.
template <typename F>
void forCells(std::int32_t n, F&& f) {
    tbb::parallel_for(tbb::blocked_range<std::int32_t>(0, n, 2048),
                      [&](const tbb::blocked_range<std::int32_t>& r) {
        for (std::int32_t i = r.begin(); i != r.end(); ++i) f(i);
    });
}

/// f(face) for every face, in parallel blocks of 4096.
template <typename F>
void forFaces(std::size_t n, F&& f) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) f(i);
    });
}

/// The part of v tangential to the unit normal n.
inline Vec3 tangential(const Vec3& v, const Vec3& n) { return v - dot(v, n) * n; }

/// The logarithmic mean (b - a) / ln(b / a) of two positive numbers: the face value of a
/// diffusivity that varies linearly between two cells, for a flux that is the same along the
/// way (the linear mean where they are within 0.1 % of each other).
inline double logarithmicMean(double a, double b) {
    const double ratio = b / a;
    return std::fabs(ratio - 1) < 1e-3 ? 0.5 * (a + b) * (1 - (ratio - 1) * (ratio - 1) / 12)
                                       : (b - a) / std::log(ratio);
}

/// Component c (0, 1, 2) of v.
inline double component(const Vec3& v, int c) { return c == 0 ? v.x : (c == 1 ? v.y : v.z); }

/// Adds the seconds since the last call (or construction) to a counter (the solver's profile).
class StageClock {
public:
    void charge(double& counter) {
        const auto now = std::chrono::steady_clock::now();
        counter += std::chrono::duration<double>(now - last_).count();
        last_ = now;
    }

private:
    std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace flowsculpt::solver
