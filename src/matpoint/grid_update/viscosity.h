#pragma once
/// (2) Implicit viscosity on the MAC grid: backward Euler per velocity component,
///   u - dt nu L u = u*,   L the face-lattice Laplacian / dx^2, nu = mu / rho [m^2/s],
/// solved by Jacobi-preconditioned CG, so that any viscosity stays stable at the flow's CFL step.
/// Unknowns: the fluid faces of the component. A neighbour face is
///   - an unknown: coupled;
///   - a wall face (normal to a wall): Dirichlet, the solid's velocity;
///   - inside a wall (tangential, two solid cells): on a slip wall no flux (zero shear, the
///     mirror condition), on a sticky wall Dirichlet 0 (no-slip);
///   - an air face: Dirichlet with its extrapolated value (the simple free-surface condition;
///     the exact traction-free condition [Batty & Bridson 2008] is not modelled).
#include <cmath>
#include <cstdint>
#include <vector>

#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid_update/pressure_projection.h"

namespace matpoint {

template <class T, int dim>
SolveReport apply_viscosity(MacGrid<T, dim>& mac, T nu, T dt, bool no_slip, double tolerance, int max_iterations = 1000) {
    SolveReport worst;
    const double c = double(dt) * double(nu) / (double(mac.dx()) * double(mac.dx()));
    if (!(c > 0)) return worst;
    for (int a = 0; a < dim; ++a) {
        std::vector<std::int32_t> face, unknown(mac.size(), -1);
        for (std::size_t i = 0; i < mac.size(); ++i)
            if (mac.kind[a][i] == FaceKind::fluid) unknown[i] = std::int32_t(face.size()), face.push_back(std::int32_t(i));
        const std::size_t n = face.size();
        if (n == 0) continue;
        const int width = 2 * dim;
        std::vector<std::int32_t> nb(n * std::size_t(width), -1);
        std::vector<double> diag(n, 1.0), b(n);
        double scale = 0;
        for (std::size_t k = 0; k < n; ++k) {
            const std::size_t i = std::size_t(face[k]);
            b[k] = double(mac.u[a][i]);
            scale = std::max(scale, std::abs(b[k]));
            for (int d = 0; d < dim; ++d)
                for (int s = 0; s < 2; ++s) {
                    const std::int32_t j = mac.neighbour(i, d, s);
                    if (j < 0) continue;
                    const FaceKind kind = mac.kind[a][std::size_t(j)];
                    if (kind == FaceKind::inside && !no_slip) continue;
                    diag[k] += c;
                    if (kind == FaceKind::fluid)
                        nb[k * std::size_t(width) + std::size_t(2 * d + s)] = unknown[std::size_t(j)];
                    else if (kind != FaceKind::inside)
                        b[k] += c * double(mac.u[a][std::size_t(j)]);
                }
        }
        // Jacobi-preconditioned CG on the SPD system diag x - c sum x_nb = b.
        auto multiply = [&](const std::vector<double>& x, std::vector<double>& y) {
            for (std::size_t k = 0; k < n; ++k) {
                double v = diag[k] * x[k];
                for (int m = 0; m < width; ++m) {
                    const std::int32_t j = nb[k * std::size_t(width) + std::size_t(m)];
                    if (j >= 0) v -= c * x[std::size_t(j)];
                }
                y[k] = v;
            }
        };
        std::vector<double> x(n), r(n), z(n), p(n), Ap(n);
        for (std::size_t k = 0; k < n; ++k) x[k] = b[k] / diag[k];
        multiply(x, Ap);
        double rmax = 0, rz = 0;
        for (std::size_t k = 0; k < n; ++k) {
            r[k] = b[k] - Ap[k];
            z[k] = r[k] / diag[k];
            p[k] = z[k];
            rz += r[k] * z[k];
            rmax = std::max(rmax, std::abs(r[k]));
        }
        const double target = tolerance * std::max(scale, 1e-300);
        SolveReport rep;
        while (rmax > target && rep.iterations < max_iterations) {
            multiply(p, Ap);
            double pAp = 0;
            for (std::size_t k = 0; k < n; ++k) pAp += p[k] * Ap[k];
            const double alpha = rz / pAp;
            rmax = 0;
            double rz_new = 0;
            for (std::size_t k = 0; k < n; ++k) {
                x[k] += alpha * p[k];
                r[k] -= alpha * Ap[k];
                z[k] = r[k] / diag[k];
                rz_new += r[k] * z[k];
                rmax = std::max(rmax, std::abs(r[k]));
            }
            const double beta = rz_new / rz;
            rz = rz_new;
            for (std::size_t k = 0; k < n; ++k) p[k] = z[k] + beta * p[k];
            ++rep.iterations;
        }
        rep.residual = rmax / std::max(scale, 1e-300);
        rep.converged = rmax <= target;
        for (std::size_t k = 0; k < n; ++k) mac.u[a][std::size_t(face[k])] = T(x[k]);
        if (rep.iterations > worst.iterations) worst.iterations = rep.iterations;
        worst.residual = std::max(worst.residual, rep.residual);
        worst.converged = worst.converged && rep.converged;
    }
    return worst;
}

}  // namespace matpoint
