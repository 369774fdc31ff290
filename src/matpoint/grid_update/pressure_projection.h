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
#include <optional>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/core/parallel.h"
#include "matpoint/core/pcg.h"
#include "matpoint/core/settings.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid_update/cut_cells.h"
#include "matpoint/grid_update/multigrid.h"
#include "matpoint/grid_update/poisson_system.h"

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

/// The preconditioner of a pressure solve, built once per matrix M: multigrid (grid_update/
/// multigrid.h, the default: iterations nearly flat in the resolution, parallel) or MIC(0)
/// (serial; its iterations grow like the cells per axis).
class PoissonPreconditioner {
public:
    template <class T, int dim>
    PoissonPreconditioner(const MacGrid<T, dim>& mac, const PoissonSystem& M, PressurePreconditioner kind) : m_M(M) {
        if (kind == PressurePreconditioner::mic0) {
            m_mic0 = mic0_factor(M);
            return;
        }
        std::vector<IVec<dim>> coords(M.cell.size());
        for (std::size_t k = 0; k < coords.size(); ++k) coords[k] = mac.coords(std::size_t(M.cell[k]));
        m_multigrid.emplace(M, coords);
    }
    /// What one solve's applications need of their own (see MultigridPreconditioner::Workspace).
    struct Workspace {
        std::optional<MultigridPreconditioner::Workspace> multigrid;
    };
    Workspace workspace() const { return m_multigrid ? Workspace{m_multigrid->workspace()} : Workspace{}; }
    /// z = M^-1 r.
    void apply(const std::vector<double>& r, std::vector<double>& z, Workspace& w) const {
        if (m_multigrid)
            m_multigrid->apply(r, z, *w.multigrid);
        else
            mic0_apply(m_M, m_mic0, r, z);
    }

private:
    const PoissonSystem& m_M;
    std::vector<double> m_mic0;
    std::optional<MultigridPreconditioner> m_multigrid;
};

/// Solves P x = b by CG (core/pcg.h) preconditioned with precon (built for P) until
/// max |r| <= tolerance * scale. Solves with the same P and precon may run at the same time.
inline SolveReport solve_poisson(const PoissonSystem& P, const PoissonPreconditioner& precon, const std::vector<double>& b,
                                 std::vector<double>& x, double tolerance, double scale, int max_iterations) {
    x.clear();  // x = 0: r = b
    PoissonPreconditioner::Workspace w = precon.workspace();
    return pcg([&](const std::vector<double>& s, std::vector<double>& y) { P.multiply(s, y); },
               [&](const std::vector<double>& r, std::vector<double>& z) { precon.apply(r, z, w); }, b, x, tolerance,
               scale, max_iterations);
}

/// The same with a preconditioner of the given kind built here.
template <class T, int dim>
SolveReport solve_poisson(const MacGrid<T, dim>& mac, const PoissonSystem& P, PressurePreconditioner kind,
                          const std::vector<double>& b, std::vector<double>& x, double tolerance, double scale,
                          int max_iterations) {
    return solve_poisson(P, PoissonPreconditioner(mac, P, kind), b, x, tolerance, scale, max_iterations);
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
    for (int a = 0; a < dim; ++a) du[a].assign(mac.size(), T(0));
    parallel_ranges(mac.size(), 8192, [&](const tbb::blocked_range<std::size_t>& r) {
        for (int a = 0; a < dim; ++a)
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                if (mac.kind[a][i] != FaceKind::fluid) continue;
                const std::int32_t lo = mac.neighbour(i, a, 0);
                const bool hi_fluid = mac.label[i] == CellLabel::fluid;
                const bool lo_fluid = lo >= 0 && mac.label[std::size_t(lo)] == CellLabel::fluid;
                double q_hi = q_of(std::int32_t(i)), q_lo = q_of(lo);
                if (hi_fluid && !lo_fluid) q_lo = q_hi * (1.0 - 1.0 / surface_theta(surface, i, lo));
                if (lo_fluid && !hi_fluid) q_hi = q_lo * (1.0 - 1.0 / surface_theta(surface, std::size_t(lo), std::int32_t(i)));
                du[a][i] = T(-(q_hi - q_lo));
            }
    });
    return du;
}

/// Net volume flux out of cell i per unit face area [m/s], sum_a F(upper face) - F(lower face), with
/// F = A_f u + (1 - A_f) u_solid on faces a collider cuts (cut, may be null: F = u).
template <class T, int dim>
double cell_outflow(const MacGrid<T, dim>& mac, std::size_t i, const CutFaces<T, dim>* cut) {
    if (!cut || !cut->any) return cell_divergence(mac, i) * double(mac.dx());
    double d = 0;
    for (int a = 0; a < dim; ++a) {
        const std::int32_t up = mac.neighbour(i, a, 1);
        if (up >= 0) d += cut->flux(a, std::size_t(up), double(mac.u[a][std::size_t(up)]));
        d -= cut->flux(a, i, double(mac.u[a][i]));
    }
    return d;
}

/// Projects the fluid face velocities: afterwards div u = 0 on the fluid cells to the tolerance
/// (the cut-cell flux where cut is given). Writes mac.pressure [Pa] (rho: the fluid density).
/// P: poisson_system(mac, surface), with &cut->open as the shares where cut is given; precon: a
/// preconditioner already built for P (null: one of `kind` is built here).
template <class T, int dim>
SolveReport project_pressure(MacGrid<T, dim>& mac, const PoissonSystem& P, T rho, T dt, double tolerance,
                             int max_iterations = 2000, const std::vector<T>& surface = {},
                             PressurePreconditioner kind = PressurePreconditioner::multigrid,
                             const CutFaces<T, dim>* cut = nullptr, const PoissonPreconditioner* precon = nullptr) {
    const std::size_t n = P.cell.size();
    const double dx = double(mac.dx());
    std::vector<double> b(n);
    parallel_ranges(n, 8192, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k != r.end(); ++k) b[k] = -cell_outflow(mac, std::size_t(P.cell[k]), cut);
    });
    P.make_compatible(b);
    std::vector<double> q;
    const double scale = max_fluid_face_speed(mac);
    const SolveReport rep = precon ? solve_poisson(P, *precon, b, q, tolerance, scale, max_iterations)
                                   : solve_poisson(mac, P, kind, b, q, tolerance, scale, max_iterations);
    const auto du = pressure_face_change(mac, P, q, surface);
    const double to_pressure = double(rho) * dx / double(dt);
    parallel_ranges(mac.size(), 4096, [&](const tbb::blocked_range<std::size_t>& r) {
        for (int a = 0; a < dim; ++a)
            for (std::size_t i = r.begin(); i != r.end(); ++i) mac.u[a][i] += du[a][i];
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const std::int32_t k = P.unknown[i];
            mac.pressure[i] = k >= 0 ? T(q[std::size_t(k)] * to_pressure) : T(0);
        }
    });
    return rep;
}

/// The volume correction as a velocity for the advection only: the gradient field du with
/// div du = source [1/s] on the fluid cells (free surface and walls as for the pressure). It never
/// enters the particle velocities, so that it moves particles apart where they crowd without
/// feeding back into the flow (a density-based position correction, after Kugelstadt et al. 2019).
/// report: what the solve did; precon as for project_pressure.
template <class T, int dim>
std::array<std::vector<T>, dim> volume_correction_velocity(const MacGrid<T, dim>& mac, const PoissonSystem& P,
                                                           const std::vector<T>& source, double tolerance,
                                                           int max_iterations, const std::vector<T>& surface,
                                                           SolveReport& report,
                                                           PressurePreconditioner kind = PressurePreconditioner::multigrid,
                                                           const PoissonPreconditioner* precon = nullptr) {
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
    report = precon ? solve_poisson(P, *precon, b, q, tolerance, scale, max_iterations)
                    : solve_poisson(mac, P, kind, b, q, tolerance, scale, max_iterations);
    return pressure_face_change(mac, P, q, surface);
}

}  // namespace matpoint
