#pragma once
/// (2) Pressure projection on the MAC grid [Bridson 2015, ch. 5]: the pressure p on the fluid
/// cells that makes the face velocities divergence-free (or match a divergence target s),
/// with free-surface cells (air) at p = 0 and solid faces keeping u.n = u_solid.n.
///
/// With q = dt p / (rho dx) [m/s], a face between cells i and j changes by u -= q_j - q_i (upper
/// minus lower), and for each fluid cell i
///   n_i q_i - sum_{fluid neighbours j} q_j = dx (s_i - div_i),
/// n_i the number of non-solid neighbours (fluid or air). The matrix is symmetric positive
/// definite as soon as every connected group of fluid cells touches air; a group that does not (a
/// closed box full of fluid, a pocket sealed by a solid) has the constant null space: its
/// right-hand side is made mean-free and its first cell pinned at q = 0, which leaves the solution
/// unique and every other equation exact.
///
/// Preconditioned CG (core/pcg.h) with modified incomplete Cholesky MIC(0) (tau = 0.97, safety
/// sigma = 0.25), in the cells' storage order (Morton): IC needs only a fixed order, not the
/// lexicographic one.
/// Stops when max_i |r_i| <= tolerance * max |u| over the fluid faces: r_i is dx times the
/// remaining divergence, so this is the relative divergence max |div u| dx / max |u|.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "matpoint/core/pcg.h"
#include "matpoint/grid/mac_grid.h"

namespace matpoint {

/// Ghost-fluid fraction theta in [0.1, 1] across the face from fluid cell i to its air neighbour j
/// (j < 0: outside the active cells): the distance [cells] from i's centre to the free surface,
/// p = 0 there. surface[i] is that distance for a fluid cell; an air cell demoted from fluid
/// (demote_surface_cells: the surface lies below its centre) keeps its own distance s < 0, and the
/// surface is then 1 + s cells from i. 1 without a surface estimate (p = 0 at the air centre).
template <class T>
double surface_theta(const std::vector<T>& surface, std::size_t i, std::int32_t j) {
    if (surface.empty()) return 1.0;
    if (j >= 0 && surface[std::size_t(j)] < T(0)) return std::clamp(1.0 + double(surface[std::size_t(j)]), 0.1, 1.0);
    return std::clamp(double(surface[i]), 0.1, 1.0);
}

/// Surface cells (fluid, next to air) whose centre lies above the free surface, s < 0 [cells]:
/// they hold only the top layer of particles, and taking them as fluid would put p = 0 at
/// theta = 0.1 above their centre, up to 0.6 cells above the real surface, each time the surface
/// rises past a cell face (a 13% fast standing wave where its amplitude is 0.3-0.5 cells). They
/// become air and keep s, so that their fluid neighbours see p = 0 at 1 + s cells
/// [Enright, Nguyen, Gibou & Fedkiw 2003]. Faces are reclassified. Returns how many were demoted.
template <class T, int dim>
std::size_t demote_surface_cells(MacGrid<T, dim>& mac, std::vector<T>& surface) {
    std::vector<std::size_t> demote;
    for (std::size_t i = 0; i < mac.size(); ++i) {
        if (mac.label[i] != CellLabel::fluid || !(surface[i] < T(0))) continue;
        bool next_to_air = false;
        for (int a = 0; a < dim && !next_to_air; ++a)
            for (int side = 0; side < 2; ++side) {
                IVec<dim> g = mac.coords(i);
                g[a] += side ? 1 : -1;
                if (mac.label_or_default(mac.neighbour(i, a, side), g) == CellLabel::air) next_to_air = true;
            }
        if (next_to_air) demote.push_back(i);
    }
    for (std::size_t i : demote) mac.label[i] = CellLabel::air;  // surface[i] < 0 stays: the marker
    if (!demote.empty()) mac.classify_faces();
    return demote.size();
}

/// The fluid-cell Poisson matrix: unknown k <-> cell index, the unknown neighbours of each
/// unknown and its diagonal n_k.
struct PoissonSystem {
    std::vector<std::int32_t> cell;        ///< cell index of unknown k
    std::vector<std::int32_t> unknown;     ///< unknown of each cell, -1 if none
    std::vector<std::int32_t> neighbours;  ///< 2 dim per unknown, -1 where none
    std::vector<double> diag;
    /// Link weight per neighbour slot (the fluid share of the face between the two cells, in
    /// (0, 1]); empty: every link weighs 1. A_kj = -weight.
    std::vector<double> weight;
    int width = 0;  ///< 2 dim

    double link(std::size_t k, int m) const { return weight.empty() ? 1.0 : weight[k * std::size_t(width) + std::size_t(m)]; }
    /// Connected groups of fluid cells that touch no air (a closed box, a pocket sealed by
    /// solids): each has the constant null space, so its first cell is pinned at q = 0 and its
    /// right-hand side made mean-free. component: per unknown, the index into `closed`, or -1.
    std::vector<std::int32_t> component;
    std::vector<std::int32_t> closed;  ///< pinned unknown of each closed group

    /// Makes b compatible: mean-free over each closed group, 0 at its pinned cell.
    void make_compatible(std::vector<double>& b) const {
        if (closed.empty()) return;
        std::vector<double> sum(closed.size(), 0.0);
        std::vector<double> count(closed.size(), 0.0);
        for (std::size_t k = 0; k < b.size(); ++k)
            if (component[k] >= 0) sum[std::size_t(component[k])] += b[k], count[std::size_t(component[k])] += 1;
        for (std::size_t k = 0; k < b.size(); ++k)
            if (component[k] >= 0) b[k] -= sum[std::size_t(component[k])] / count[std::size_t(component[k])];
        for (std::int32_t k : closed) b[std::size_t(k)] = 0;
    }

    void multiply(const std::vector<double>& x, std::vector<double>& y) const {
        for (std::size_t k = 0; k < cell.size(); ++k) {
            double s = diag[k] * x[k];
            for (int n = 0; n < width; ++n) {
                const std::int32_t j = neighbours[k * std::size_t(width) + std::size_t(n)];
                if (j >= 0) s -= link(k, n) * x[std::size_t(j)];
            }
            y[k] = s;
        }
    }
};

/// Connected groups of unknowns (flood fill in unknown order: deterministic) that touch no air and
/// are not open (open[k]: a moving solid takes up its pressure) are closed: each gets its first
/// unknown pinned at q = 0, whose links are cut (its neighbours see it as a Dirichlet cell).
inline void pin_closed_groups(PoissonSystem& P, const std::vector<char>& open) {
    const std::size_t n = P.cell.size();
    const auto W = std::size_t(P.width);
    std::vector<std::int32_t> group(n, -1), stack;
    std::int32_t groups = 0;
    P.component.assign(n, -1);
    for (std::size_t k0 = 0; k0 < n; ++k0) {
        if (group[k0] >= 0) continue;
        std::vector<std::int32_t> members;
        bool is_open = false;
        stack.assign(1, std::int32_t(k0));
        group[k0] = groups;
        while (!stack.empty()) {
            const std::int32_t k = stack.back();
            stack.pop_back();
            members.push_back(k);
            is_open = is_open || open[std::size_t(k)];
            for (std::size_t m = 0; m < W; ++m) {
                const std::int32_t j = P.neighbours[std::size_t(k) * W + m];
                if (j >= 0 && group[std::size_t(j)] < 0) group[std::size_t(j)] = groups, stack.push_back(j);
            }
        }
        ++groups;
        if (is_open) continue;
        const std::int32_t pin = *std::min_element(members.begin(), members.end());
        for (std::int32_t k : members) P.component[std::size_t(k)] = std::int32_t(P.closed.size());
        P.closed.push_back(pin);
    }
    std::vector<char> is_pin(n, 0);
    for (std::int32_t k : P.closed) {
        is_pin[std::size_t(k)] = 1;
        // A fluid cell with no face open to the liquid (shut in by a body's cells) is a group of
        // its own with diagonal 0: 1 keeps the pinned row q = 0 (a zero pivot made MIC(0) 1/0).
        if (!(P.diag[std::size_t(k)] > 0)) P.diag[std::size_t(k)] = 1;
    }
    if (!P.closed.empty())
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t m = 0; m < W; ++m) {
                std::int32_t& j = P.neighbours[k * W + m];
                if (j >= 0 && (is_pin[std::size_t(j)] || is_pin[k])) j = -1;
            }
}

/// The Poisson system of the fluid cells of mac. surface (optional, per cell): the distance [cells]
/// from a fluid cell's centre to the free surface; a fluid cell next to air then sees p = 0 at that
/// distance, clamped to [0.1, 1] (ghost fluid [Enright et al. 2003; Gibou et al. 2002]): the link
/// weighs 1 / theta instead of 1. Empty: p = 0 at the air cell's centre (theta = 1).
/// share (optional, per axis and cell): the fluid share A_f of the lower face's area (the rest
/// belongs to a moving solid, grid_update/coupled_projection.h); links and air faces weigh A_f.
/// open (optional, per cell): cells whose pressure also acts on a moving solid, so that their
/// group is never closed.
template <class T, int dim>
PoissonSystem poisson_system(const MacGrid<T, dim>& mac, const std::vector<T>& surface = {},
                             const std::array<std::vector<T>, std::size_t(dim)>* share = nullptr,
                             const std::vector<char>* open = nullptr) {
    PoissonSystem P;
    P.width = 2 * dim;
    P.unknown.assign(mac.size(), -1);
    for (std::size_t i = 0; i < mac.size(); ++i)
        if (mac.label[i] == CellLabel::fluid) {
            P.unknown[i] = std::int32_t(P.cell.size());
            P.cell.push_back(std::int32_t(i));
        }
    const std::size_t n = P.cell.size();
    P.neighbours.assign(n * std::size_t(P.width), -1);
    P.diag.assign(n, 0.0);
    if (share) P.weight.assign(n * std::size_t(P.width), 0.0);
    std::vector<char> opens(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
        const std::size_t i = std::size_t(P.cell[k]);
        if (open) opens[k] = (*open)[i];
        for (int a = 0; a < dim; ++a)
            for (int s = 0; s < 2; ++s) {
                const std::int32_t j = mac.neighbour(i, a, s);
                IVec<dim> g = mac.coords(i);
                g[a] += s ? 1 : -1;
                const CellLabel l = mac.label_or_default(j, g);
                const std::int32_t face = s ? j : std::int32_t(i);  // the cell storing the face (-1: inactive)
                const double w = share && face >= 0 ? double((*share)[a][std::size_t(face)]) : 1.0;
                if (l == CellLabel::solid || !(w > 0)) continue;
                const std::size_t slot = k * std::size_t(P.width) + std::size_t(2 * a + s);
                if (l == CellLabel::fluid) {
                    P.diag[k] += w;
                    P.neighbours[slot] = P.unknown[std::size_t(j)];
                    if (share) P.weight[slot] = w;
                } else {
                    P.diag[k] += w / surface_theta(surface, i, j);
                    opens[k] = 1;
                }
            }
    }
    pin_closed_groups(P, opens);
    return P;
}

/// MIC(0) factor: precon_k = 1 / sqrt(e_k) [Bridson 2015, fig. 5.7], for any fixed order and
/// link weights w (A_kj = -w_kj): e_k = A_kk - sum_{j < k} (w_kj precon_j)^2 (1 + tau sum_l w_jl / w_kj),
/// l the later neighbours of j other than k.
inline std::vector<double> mic0_factor(const PoissonSystem& P, double tau = 0.97, double sigma = 0.25) {
    const std::size_t n = P.cell.size();
    const auto W = std::size_t(P.width);
    std::vector<double> precon(n, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
        double e = P.diag[k];
        for (int m = 0; m < P.width; ++m) {
            const std::int32_t j = P.neighbours[k * W + std::size_t(m)];
            if (j < 0 || std::size_t(j) >= k) continue;
            const double wkj = P.link(k, m);
            const double pj2 = precon[std::size_t(j)] * precon[std::size_t(j)];
            double later = 0;  // the modification from j's other later neighbours
            for (int l = 0; l < P.width; ++l) {
                const std::int32_t o = P.neighbours[std::size_t(j) * W + std::size_t(l)];
                if (o >= 0 && o > j && std::size_t(o) != k) later += P.link(std::size_t(j), l);
            }
            e -= wkj * wkj * pj2 + tau * wkj * later * pj2;
        }
        if (e < sigma * P.diag[k]) e = P.diag[k];
        precon[k] = 1.0 / std::sqrt(e);
    }
    return precon;
}

/// z = M^-1 r with M = (L)(L^T) from mic0_factor.
inline void mic0_apply(const PoissonSystem& P, const std::vector<double>& precon, const std::vector<double>& r,
                       std::vector<double>& z) {
    const std::size_t n = P.cell.size();
    const auto W = std::size_t(P.width);
    std::vector<double>& q = z;  // forward pass in place
    for (std::size_t k = 0; k < n; ++k) {
        double t = r[k];
        for (int m = 0; m < P.width; ++m) {
            const std::int32_t j = P.neighbours[k * W + std::size_t(m)];
            if (j >= 0 && std::size_t(j) < k) t += P.link(k, m) * precon[std::size_t(j)] * q[std::size_t(j)];
        }
        q[k] = t * precon[k];
    }
    for (std::size_t k = n; k-- > 0;) {
        double t = q[k];
        for (int m = 0; m < P.width; ++m) {
            const std::int32_t j = P.neighbours[k * W + std::size_t(m)];
            if (j >= 0 && std::size_t(j) > k) t += P.link(k, m) * precon[k] * z[std::size_t(j)];
        }
        z[k] = t * precon[k];
    }
}

/// Solves P x = b by MIC(0)-preconditioned CG (core/pcg.h) until max |r| <= tolerance * scale.
inline SolveReport solve_poisson(const PoissonSystem& P, const std::vector<double>& b, std::vector<double>& x,
                                 double tolerance, double scale, int max_iterations) {
    const std::vector<double> precon = mic0_factor(P);
    x.clear();  // x = 0: r = b
    return pcg([&](const std::vector<double>& s, std::vector<double>& y) { P.multiply(s, y); },
               [&](const std::vector<double>& r, std::vector<double>& z) { mic0_apply(P, precon, r, z); }, b, x,
               tolerance, scale, max_iterations);
}

/// Discrete divergence of cell i [1/s] (sum over axes of upper minus lower face velocity, / dx).
template <class T, int dim>
double cell_divergence(const MacGrid<T, dim>& mac, std::size_t i) {
    double d = 0;
    for (int a = 0; a < dim; ++a) {
        const std::int32_t up = mac.neighbour(i, a, 1);
        const double u_up = up >= 0 ? double(mac.u[a][std::size_t(up)]) : 0.0;
        d += u_up - double(mac.u[a][i]);
    }
    return d / double(mac.dx());
}

/// Largest |u| over the fluid faces [m/s].
template <class T, int dim>
double max_fluid_face_speed(const MacGrid<T, dim>& mac) {
    double m = 0;
    for (int a = 0; a < dim; ++a)
        for (std::size_t i = 0; i < mac.size(); ++i)
            if (mac.kind[a][i] == FaceKind::fluid) m = std::max(m, std::abs(double(mac.u[a][i])));
    return m;
}

/// The face changes -(q_hi - q_lo) of the fluid faces for q on the fluid cells of P.
template <class T, int dim>
std::array<std::vector<T>, dim> pressure_face_change(const MacGrid<T, dim>& mac, const PoissonSystem& P,
                                                     const std::vector<double>& q, const std::vector<T>& surface) {
    auto q_of = [&](std::int32_t cell) {
        if (cell < 0) return 0.0;
        const std::int32_t k = P.unknown[std::size_t(cell)];
        return k >= 0 ? q[std::size_t(k)] : 0.0;
    };
    std::array<std::vector<T>, dim> du;
    // -(q_hi - q_lo); across the free surface the air side is the ghost value q (theta - 1) / theta.
    for (int a = 0; a < dim; ++a) {
        du[a].assign(mac.size(), T(0));
        for (std::size_t i = 0; i < mac.size(); ++i) {
            if (mac.kind[a][i] != FaceKind::fluid) continue;
            const std::int32_t lo = mac.neighbour(i, a, 0);
            const bool hi_fluid = mac.label[i] == CellLabel::fluid;
            const bool lo_fluid = lo >= 0 && mac.label[std::size_t(lo)] == CellLabel::fluid;
            double q_hi = q_of(std::int32_t(i)), q_lo = q_of(lo);
            if (hi_fluid && !lo_fluid) q_lo = q_hi * (1.0 - 1.0 / surface_theta(surface, i, lo));
            if (lo_fluid && !hi_fluid) q_hi = q_lo * (1.0 - 1.0 / surface_theta(surface, std::size_t(lo), std::int32_t(i)));
            du[a][i] = T(-(q_hi - q_lo));
        }
    }
    return du;
}

/// Projects the fluid face velocities: afterwards div u = 0 on the fluid cells to the tolerance.
/// Writes mac.pressure [Pa] (rho: the fluid density). P: poisson_system(mac, surface).
template <class T, int dim>
SolveReport project_pressure(MacGrid<T, dim>& mac, const PoissonSystem& P, T rho, T dt, double tolerance,
                             int max_iterations = 2000, const std::vector<T>& surface = {}) {
    const std::size_t n = P.cell.size();
    const double dx = double(mac.dx());
    std::vector<double> b(n);
    for (std::size_t k = 0; k < n; ++k) b[k] = -dx * cell_divergence(mac, std::size_t(P.cell[k]));
    P.make_compatible(b);
    std::vector<double> q;
    const SolveReport rep = solve_poisson(P, b, q, tolerance, max_fluid_face_speed(mac), max_iterations);
    const auto du = pressure_face_change(mac, P, q, surface);
    for (int a = 0; a < dim; ++a)
        for (std::size_t i = 0; i < mac.size(); ++i) mac.u[a][i] += du[a][i];
    const double to_pressure = double(rho) * dx / double(dt);
    for (std::size_t i = 0; i < mac.size(); ++i) {
        const std::int32_t k = P.unknown[i];
        mac.pressure[i] = k >= 0 ? T(q[std::size_t(k)] * to_pressure) : T(0);
    }
    return rep;
}

/// The volume correction as a velocity for the advection only: the gradient field du with
/// div du = source [1/s] on the fluid cells (free surface and walls as for the pressure). It never
/// enters the particle velocities, so that it moves particles apart where they crowd without
/// feeding back into the flow (a density-based position correction, after Kugelstadt et al. 2019).
/// report: what the solve did.
template <class T, int dim>
std::array<std::vector<T>, dim> volume_correction_velocity(const MacGrid<T, dim>& mac, const PoissonSystem& P,
                                                           const std::vector<T>& source, double tolerance,
                                                           int max_iterations, const std::vector<T>& surface,
                                                           SolveReport& report) {
    const std::size_t n = P.cell.size();
    const double dx = double(mac.dx());
    std::vector<double> b(n);
    double scale = 0;
    for (std::size_t k = 0; k < n; ++k) {
        b[k] = dx * double(source[std::size_t(P.cell[k])]);
        scale = std::max(scale, std::abs(b[k]));
    }
    P.make_compatible(b);
    std::vector<double> q;
    report = solve_poisson(P, b, q, tolerance, scale, max_iterations);
    return pressure_face_change(mac, P, q, surface);
}

}  // namespace matpoint
