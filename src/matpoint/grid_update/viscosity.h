#pragma once
/// (2) Implicit viscosity on the MAC grid: backward Euler per velocity component,
///   u - dt nu L u = u*,   L the face-lattice Laplacian / dx^2, nu = mu / rho [m^2/s],
/// solved by Jacobi-preconditioned CG (core/pcg.h), so that any viscosity stays stable at the flow's
/// CFL step.
/// Unknowns: the fluid faces of the component. A neighbour face is
///   - an unknown: coupled;
///   - a wall face (normal to a wall): Dirichlet, the solid's velocity;
///   - inside a wall (tangential, two solid cells): on a slip wall no flux (zero shear, the
///     mirror condition), on a sticky wall Dirichlet 0 (no-slip);
///   - a face held at a body's velocity (on or inside a no-slip MPM body, two-way coupling):
///     Dirichlet with that velocity;
///   - an air face: Dirichlet with its extrapolated value (the simple free-surface condition;
///     the exact traction-free condition [Batty & Bridson 2008] is not modelled).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/core/parallel.h"

#include "matpoint/core/pcg.h"
#include "matpoint/grid/mac_grid.h"

namespace matpoint {

/// The backward-Euler system of velocity component a: its unknown faces, the face-neighbour table
/// (-1: none, or not an unknown), the diagonal 1 + c (number of coupled neighbours) and the
/// right-hand side u* + c (Dirichlet neighbour values).
template <int dim>
struct ViscositySystem {
    static constexpr int width = 2 * dim;
    std::vector<std::int32_t> face;  ///< cell index of unknown k
    std::vector<std::int32_t> neighbours;
    std::vector<double> diag, b;
    double c = 0;      ///< dt nu / dx^2
    double scale = 0;  ///< max |u*| (the tolerance is relative to it)

    /// y = A x: diag x - c sum of the unknown neighbours.
    void multiply(const std::vector<double>& x, std::vector<double>& y) const {
        parallel_ranges(face.size(), 4096, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                double v = diag[k] * x[k];
                for (int m = 0; m < width; ++m) {
                    const std::int32_t j = neighbours[k * std::size_t(width) + std::size_t(m)];
                    if (j >= 0) v -= c * x[std::size_t(j)];
                }
                y[k] = v;
            }
        });
    }
};

template <class T, int dim>
ViscositySystem<dim> viscosity_system(const MacGrid<T, dim>& mac, int a, double c, bool no_slip,
                                      const std::vector<char>* held = nullptr) {
    ViscositySystem<dim> S;
    S.c = c;
    std::vector<std::int32_t> unknown(mac.size(), -1);
    for (std::size_t i = 0; i < mac.size(); ++i)
        if (mac.kind[a][i] == FaceKind::fluid) unknown[i] = std::int32_t(S.face.size()), S.face.push_back(std::int32_t(i));
    const std::size_t n = S.face.size();
    S.neighbours.assign(n * std::size_t(S.width), -1);
    S.diag.assign(n, 1.0);
    S.b.resize(n);
    parallel_ranges(n, 4096, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k != r.end(); ++k) {
            const std::size_t i = std::size_t(S.face[k]);
            S.b[k] = double(mac.u[a][i]);
            for (int d = 0; d < dim; ++d)
                for (int s = 0; s < 2; ++s) {
                    const std::int32_t j = mac.neighbour(i, d, s);
                    if (j < 0) continue;
                    const FaceKind kind = mac.kind[a][std::size_t(j)];
                    if (held && !held->empty() && (*held)[std::size_t(j)]) {
                        S.diag[k] += c;
                        S.b[k] += c * double(mac.u[a][std::size_t(j)]);
                        continue;
                    }
                    if (kind == FaceKind::inside && !no_slip) continue;
                    S.diag[k] += c;
                    if (kind == FaceKind::fluid)
                        S.neighbours[k * std::size_t(S.width) + std::size_t(2 * d + s)] = unknown[std::size_t(j)];
                    else if (kind != FaceKind::inside)
                        S.b[k] += c * double(mac.u[a][std::size_t(j)]);
                }
        }
    });
    for (std::size_t k = 0; k < n; ++k) S.scale = std::max(S.scale, std::abs(double(mac.u[a][std::size_t(S.face[k])])));
    return S;
}

/// Solves each component's system by Jacobi-preconditioned CG (core/pcg.h) from x = b / diag, and
/// writes the result to mac.u. Returns the worst component's report (most iterations, largest
/// residual, converged only if all did). held (optional, per axis and face): faces held at their velocity.
template <class T, int dim>
SolveReport apply_viscosity(MacGrid<T, dim>& mac, T nu, T dt, bool no_slip, double tolerance, int max_iterations = 1000,
                            const std::array<std::vector<char>, std::size_t(dim)>* held = nullptr) {
    SolveReport worst;
    const double c = double(dt) * double(nu) / (double(mac.dx()) * double(mac.dx()));
    if (!(c > 0)) return worst;
    // The components' systems share nothing (each reads and writes its own u[a]): solved side by side.
    std::array<SolveReport, std::size_t(dim)> reports;
    tbb::parallel_for(0, dim, [&](int a) {
        const ViscositySystem<dim> S = viscosity_system(mac, a, c, no_slip, held ? &(*held)[std::size_t(a)] : nullptr);
        const std::size_t n = S.face.size();
        if (n == 0) return;
        std::vector<double> x(n);
        for (std::size_t k = 0; k < n; ++k) x[k] = S.b[k] / S.diag[k];
        reports[std::size_t(a)] = pcg([&](const std::vector<double>& v, std::vector<double>& y) { S.multiply(v, y); },
                                      [&](const std::vector<double>& r, std::vector<double>& z) {
                                          for (std::size_t k = 0; k < n; ++k) z[k] = r[k] / S.diag[k];
                                      },
                                      S.b, x, tolerance, S.scale, max_iterations);
        for (std::size_t k = 0; k < n; ++k) mac.u[a][std::size_t(S.face[k])] = T(x[k]);
    });
    for (const SolveReport& rep : reports) {
        if (rep.iterations > worst.iterations) worst.iterations = rep.iterations;
        worst.residual = std::max(worst.residual, rep.residual);
        worst.converged = worst.converged && rep.converged;
    }
    return worst;
}

}  // namespace matpoint
