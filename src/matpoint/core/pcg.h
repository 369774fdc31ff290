#pragma once
/// The one preconditioned conjugate gradient of matpoint [Shewchuk 1994, sec. B3; Bridson 2015,
/// ch. 5]: the pressure projection (MIC(0)), the volume correction (MIC(0)) and the implicit
/// viscosity (Jacobi) each pass their matrix and preconditioner to it.
///
/// For a symmetric positive definite A and preconditioner M ~ A:
///   r = b - A x, z = M^-1 r, s = z; repeat: alpha = (z.r) / (s.A s), x += alpha s, r -= alpha A s,
///   stop when max |r_i| <= tolerance * scale; z = M^-1 r, beta = (z_new.r_new) / (z.r), s = z + beta s.
/// The stopping test is on the largest residual entry, which for the pressure is dx times the
/// remaining divergence. The vector updates run in parallel; each dot product sums fixed chunks of
/// 4096 entries (in parallel) and then the chunks in order, so the result does not depend on the
/// thread count.
#include <algorithm>
#include <cmath>
#include <vector>

#include "matpoint/core/parallel.h"

namespace matpoint {

/// What an iterative solve did. A solve with converged == false stopped at its iteration limit:
/// callers report it (ProjectionStats, stats.csv, the run log) and never drop it silently.
struct SolveReport {
    int iterations = 0;
    double residual = 0;  ///< max |r| / scale at the end (for the pressure: the relative divergence)
    bool converged = true;
};

/// Solves A x = b. multiply(x, y) sets y = A x, precondition(r, z) sets z = M^-1 r (both on
/// vectors of b's size). x: the initial guess (of b's size), or empty for x = 0 (then r = b
/// exactly, no product). Stops when max |r| <= tolerance * scale or after max_iterations updates.
template <class Multiply, class Precondition>
SolveReport pcg(Multiply&& multiply, Precondition&& precondition, const std::vector<double>& b, std::vector<double>& x,
                double tolerance, double scale, int max_iterations) {
    const std::size_t n = b.size();
    SolveReport rep;
    std::vector<double> r(n), z(n), s(n), As(n);
    if (x.empty()) {
        x.assign(n, 0.0);
        r = b;
    } else {
        multiply(x, As);
        for (std::size_t k = 0; k < n; ++k) r[k] = b[k] - As[k];
    }
    if (n == 0) return rep;
    constexpr std::size_t chunk = 4096;
    const std::size_t chunks = (n + chunk - 1) / chunk;
    std::vector<double> partial(chunks);
    auto over_chunks = [&](auto&& f) {  // f(begin, end) -> double, per chunk, into partial
        parallel_ranges(chunks, 1, [&](const tbb::blocked_range<std::size_t>& range) {
            for (std::size_t c = range.begin(); c != range.end(); ++c) partial[c] = f(c * chunk, std::min(n, (c + 1) * chunk));
        });
    };
    auto max_abs = [&](const std::vector<double>& v) {
        over_chunks([&](std::size_t first, std::size_t last) {
            double m = 0;
            for (std::size_t i = first; i < last; ++i) m = std::max(m, std::abs(v[i]));
            return m;
        });
        double m = 0;
        for (double p : partial) m = std::max(m, p);
        return m;
    };
    auto dot = [&](const std::vector<double>& u, const std::vector<double>& v) {
        over_chunks([&](std::size_t first, std::size_t last) {
            double sum = 0;
            for (std::size_t i = first; i < last; ++i) sum += u[i] * v[i];
            return sum;
        });
        double sum = 0;
        for (double p : partial) sum += p;
        return sum;
    };
    auto update = [&](auto&& f) {  // f(i) for every entry, in parallel
        parallel_ranges(n, chunk, [&](const tbb::blocked_range<std::size_t>& range) {
            for (std::size_t i = range.begin(); i != range.end(); ++i) f(i);
        });
    };
    const double denominator = std::max(scale, 1e-300);
    const double target = tolerance * denominator;
    double rmax = max_abs(r);
    if (rmax > target) {
        precondition(r, z);
        s = z;
        double rho = dot(z, r);
        for (int it = 1; it <= max_iterations; ++it) {
            multiply(s, As);
            const double alpha = rho / dot(s, As);
            update([&](std::size_t k) { x[k] += alpha * s[k], r[k] -= alpha * As[k]; });
            rep.iterations = it;
            rmax = max_abs(r);
            if (!(rmax > target)) break;  // (also on NaN: a broken system stops at once)
            precondition(r, z);
            const double rho_new = dot(z, r);
            const double beta = rho_new / rho;
            rho = rho_new;
            update([&](std::size_t k) { s[k] = z[k] + beta * s[k]; });
        }
    }
    rep.residual = rmax / denominator;
    rep.converged = rmax <= target;
    return rep;
}

}  // namespace matpoint
