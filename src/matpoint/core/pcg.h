#pragma once
/// The one preconditioned conjugate gradient of matpoint [Shewchuk 1994, sec. B3; Bridson 2015,
/// ch. 5]: the pressure projection (MIC(0)), the volume correction (MIC(0)) and the implicit
/// viscosity (Jacobi) each pass their matrix and preconditioner to it.
///
/// For a symmetric positive definite A and preconditioner M ~ A:
///   r = b - A x, z = M^-1 r, s = z; repeat: alpha = (z.r) / (s.A s), x += alpha s, r -= alpha A s,
///   stop when max |r_i| <= tolerance * scale; z = M^-1 r, beta = (z_new.r_new) / (z.r), s = z + beta s.
/// The stopping test is on the largest residual entry, which for the pressure is dx times the
/// remaining divergence. Sums run in index order: the result does not depend on the thread count.
#include <algorithm>
#include <cmath>
#include <vector>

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
    auto max_abs = [](const std::vector<double>& v) {
        double m = 0;
        for (double e : v) m = std::max(m, std::abs(e));
        return m;
    };
    auto dot = [](const std::vector<double>& u, const std::vector<double>& v) {
        double sum = 0;
        for (std::size_t i = 0; i < u.size(); ++i) sum += u[i] * v[i];
        return sum;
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
            for (std::size_t k = 0; k < n; ++k) x[k] += alpha * s[k], r[k] -= alpha * As[k];
            rep.iterations = it;
            rmax = max_abs(r);
            if (!(rmax > target)) break;  // (also on NaN: a broken system stops at once)
            precondition(r, z);
            const double rho_new = dot(z, r);
            const double beta = rho_new / rho;
            rho = rho_new;
            for (std::size_t k = 0; k < n; ++k) s[k] = z[k] + beta * s[k];
        }
    }
    rep.residual = rmax / denominator;
    rep.converged = rmax <= target;
    return rep;
}

}  // namespace matpoint
