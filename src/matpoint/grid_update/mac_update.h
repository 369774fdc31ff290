#pragma once
/// (2) Grid update for the projection fluids, the parts around the solves: cell labels, solid
/// face velocities, gravity, velocity extrapolation into air, and the cell densities that the
/// volume correction reads.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/core/parallel.h"
#include "matpoint/colliders/collider.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid/mac_stencil.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particles/material_runs.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// Labels: solid outside the domain; fluid where a particle is (also where a collider covers the
/// cell's centre: a cut cell, grid_update/cut_cells.h); solid where a collider's signed distance
/// at the centre of a cell without particles is negative; air elsewhere. Then classifies the faces.
template <class T, int dim>
void label_cells(MacGrid<T, dim>& mac, const std::vector<Collider<dim>>& colliders, double t) {
    parallel_ranges(mac.size(), 4096, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            if (mac.label[i] == CellLabel::solid) continue;
            bool solid = false;
            for (const Collider<dim>& c : colliders)
                if (c.phi(mac.cell_centre(mac.coords(i)).template cast<double>(), t) < 0) solid = true;
            if (mac.holds_particle(i))
                mac.label[i] = CellLabel::fluid;
            else if (solid)
                mac.label[i] = CellLabel::solid;
        }
    });
    mac.classify_faces();
}

/// Wall faces get the solid's normal velocity: 0 on the domain walls, the collider's velocity at
/// the face centre for collider cells (u.n = u_solid.n).
template <class T, int dim>
void set_wall_velocities(MacGrid<T, dim>& mac, const std::vector<Collider<dim>>& colliders, double t) {
    parallel_ranges(mac.size(), 4096, [&](const tbb::blocked_range<std::size_t>& r) {
        for (int a = 0; a < dim; ++a)
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                if (mac.kind[a][i] != FaceKind::wall) continue;
                T u = T(0);
                const Vec<double, dim> xf = mac.face_centre(mac.coords(i), a).template cast<double>();
                for (const Collider<dim>& c : colliders)
                    if (c.phi(xf, t) < 0.5 * double(mac.dx())) u = T(c.velocity_at(xf, t)[a]);
                mac.u[a][i] = u;
            }
    });
}

/// Gravity on the fluid faces.
template <class T, int dim>
void apply_mac_gravity(MacGrid<T, dim>& mac, const Vec<T, dim>& g, T dt) {
    parallel_ranges(mac.size(), 16384, [&](const tbb::blocked_range<std::size_t>& r) {
        for (int a = 0; a < dim; ++a)
            if (g[a] != T(0))
                for (std::size_t i = r.begin(); i != r.end(); ++i)
                    if (mac.kind[a][i] == FaceKind::fluid) mac.u[a][i] += dt * g[a];
    });
}

/// Extrapolates face velocities from the known faces (`known` per component: fluid faces with
/// a value, and wall faces) to the others, `layers` rings outwards: each unknown face next to a
/// known one (same component, one face step along any axis) takes their average. Wall faces are
/// known from the start and keep the solid's velocity. Jacobi-style rings: the result does not depend on the cell order.
/// known: one std::vector<std::uint8_t> per component (std::array of dim), updated in place.
template <class T, int dim, class Known>
void extrapolate_velocities(MacGrid<T, dim>& mac, Known& known, int layers) {
    tbb::parallel_for(0, dim, [&](int a) {  // the components side by side: each reads and writes its own
        std::vector<std::uint32_t> todo;  // the faces still unknown, in cell order
        std::vector<T> value;
        std::vector<std::uint8_t> newly;
        auto& u = mac.u[a];
        auto& k = known[std::size_t(a)];
        for (std::size_t i = 0; i < mac.size(); ++i)
            if (!k[i]) todo.push_back(std::uint32_t(i));
        for (int layer = 0; layer < layers && !todo.empty(); ++layer) {
            // Pass 1 reads u and k only; pass 2 writes the new ring: the same for any thread count.
            value.resize(todo.size()), newly.resize(todo.size());
            parallel_ranges(todo.size(), 2048, [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t e = r.begin(); e != r.end(); ++e) {
                    const std::size_t i = todo[e];
                    T sum = T(0);
                    int n = 0;
                    for (int b = 0; b < dim; ++b)
                        for (int side = 0; side < 2; ++side) {
                            const std::int32_t j = mac.neighbour(i, b, side);
                            if (j >= 0 && k[std::size_t(j)]) sum += u[std::size_t(j)], ++n;
                        }
                    newly[e] = n > 0;
                    if (n > 0) value[e] = sum / T(n);
                }
            });
            std::size_t kept = 0;
            for (std::size_t e = 0; e < todo.size(); ++e) {
                if (newly[e])
                    u[todo[e]] = value[e], k[todo[e]] = 1;
                else
                    todo[kept++] = todo[e];
            }
            if (kept == todo.size()) break;
            todo.resize(kept);
        }
    });
}

/// The part W of the kernel around a point of cell i that lies inside the domain:
/// prod_b (F(d_lo) + F(d_hi) - 1), d the distances [cells] from the point to the walls of axis b
/// and F = Kernel::cdf. The point is the cell's centre (axis < 0) or its lower face along axis. A
/// full cell (or face) next to a wall reads W of rest through the kernel (1/6 light for the
/// quadratic B-spline's centre one cell in), so densities and face masses are divided by it.
template <class Kernel, class T, int dim>
double kernel_part_inside(const MacGrid<T, dim>& mac, std::size_t i, int axis = -1) {
    double inside = 1;
    const IVec<dim>& g = mac.coords(i);
    for (int b = 0; b < dim; ++b) {
        const double d_lo = g[b] + (b == axis ? 0.0 : 0.5), d_hi = mac.domain_cells()[b] - d_lo;
        inside *= std::max(1e-6, Kernel::cdf(d_lo) + Kernel::cdf(d_hi) - 1.0);
    }
    return inside;
}

/// rho_c /= dx^dim W_c, W_c the part of the quadratic kernel inside the domain (see cell_densities).
template <class T, int dim>
void divide_by_cell_volume_inside(const MacGrid<T, dim>& mac, std::vector<T>& rho) {
    T cell_volume = T(1);
    for (int a = 0; a < dim; ++a) cell_volume *= mac.dx();
    parallel_ranges(mac.size(), 8192, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
            rho[i] /= cell_volume * T(kernel_part_inside<QuadraticKernel>(mac, i));
    });
}

/// Fluid density at the cell centres from the particle masses with the quadratic B-spline,
/// rho_c = sum_p w_cp m_p / dx^dim / W_c [kg/m^3], for every active cell, of the particles of the
/// materials in `fluid`. W_c is the part of the
/// kernel inside the domain, prod_a (F(d_lo) + F(d_hi) - 1) with d the distances [cells] from the
/// centre to the two walls of axis a: without it a full cell next to a wall would read 1/6 light
/// (a Shepard correction for the walls; colliders are not corrected).
template <class T, int dim>
std::vector<T> cell_densities(const MacGrid<T, dim>& mac, const ParticleSet<T, dim>& p, const MaterialMask& fluid = {}) {
    std::vector<T> rho(mac.size(), T(0));
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (!fluid.contains(p.material[i])) continue;
        for_each_lattice_node<QuadraticKernel>(mac, cell_lattice_position(mac, p.x[i]), [&](std::size_t c, T w, const Vec<T, dim>&, const IVec<dim>&, const auto&) {
            rho[c] += w * p.m[i];
        });
    }
    divide_by_cell_volume_inside(mac, rho);
    return rho;
}

/// The same for the particles whose positions mac was rebuilt from (ids as for particles_to_mac),
/// scattered block colour by block colour in parallel (bitwise the same for any thread count),
/// each block's particles into a dense copy of its window first (p2g/particles_to_mac.h).
template <class T, int dim>
std::vector<T> cell_densities(const MacGrid<T, dim>& mac, const ParticleSet<T, dim>& p, const std::uint32_t* ids) {
    constexpr int S = QuadraticKernel::support, W = MacWindow<dim>::width;
    std::array<std::vector<T>, 1> rho{std::vector<T>(mac.size(), T(0))};
    for_each_position_block_coloured(mac, [&](std::size_t, const MacWindow<dim>& window, const std::uint32_t* first,
                                              const std::uint32_t* last) {
        WindowFaces<T, dim, 1> mass;
        mass.zero();
        for (const std::uint32_t* k = first; k != last; ++k) {
            const std::size_t i = ids ? ids[*k] : *k;
            const MacStencils<QuadraticKernel, T, dim> s(mac, p.x[i]);
            const int start = s.window_start(window, dim);  // the cell centres' lattice
            if (start < 0) {
                for_each_lattice_node<QuadraticKernel>(mac, cell_lattice_position(mac, p.x[i]),
                                                       [&](std::size_t c, T w, const Vec<T, dim>&, const IVec<dim>&, const auto&) {
                                                           rho[0][c] += w * p.m[i];
                                                       });
                continue;
            }
            T* m = mass.v[0].data() + start;
            const auto &w0 = s.weights(dim, 0), &w1 = s.weights(dim, 1), &w2 = s.weights(dim, dim - 1);
            for (int kz = 0; kz < (dim == 3 ? S : 1); ++kz)
                for (int j = 0; j < S; ++j) {
                    const T wr = w1[std::size_t(j)] * (dim == 3 ? w2[std::size_t(kz)] : T(1)) * p.m[i];
                    for (int c = 0; c < S; ++c) m[(j + kz * W) * W + c] += w0[std::size_t(c)] * wr;
                }
        }
        mass.add_to(window, rho);
    });
    divide_by_cell_volume_inside(mac, rho[0]);
    return std::move(rho[0]);
}

/// s with F(s) = f for f in [0, 1], F the quadratic B-spline's cumulative integral (the density a
/// cell centre sees, as a fraction of rest, when liquid fills everything below a flat surface at
/// signed distance s [cells] from it), in closed form: F is (1.5 + s)^3 / 6 on [-1.5, -0.5]
/// (f <= 1/6), 1 - (1.5 - s)^3 / 6 on [0.5, 1.5] (f >= 5/6), and 1/2 + 3 s / 4 - s^3 / 3 between,
/// a cubic with three real roots whose middle one is s = sqrt(3) cos(acos(c) / 3 - 2 pi / 3),
/// c = -4 (f - 1/2) / sqrt(3) (the trigonometric solution). |F(s) - f| < 1e-15 (bisection and
/// Newton before: 4% of the 2D projection step, measured).
inline double inverse_quadratic_bspline_cdf(double f) {
    if (f <= 0) return -1.5;
    if (f >= 1) return 1.5;
    if (f <= 1.0 / 6.0) return std::cbrt(6.0 * f) - 1.5;
    if (f >= 5.0 / 6.0) return 1.5 - std::cbrt(6.0 * (1.0 - f));
    const double sqrt3 = std::sqrt(3.0), pi = 3.14159265358979323846;
    const double c = std::clamp(-4.0 * (f - 0.5) / sqrt3, -1.0, 1.0);
    return sqrt3 * std::cos(std::acos(c) / 3.0 - 2.0 * pi / 3.0);
}

/// Distance [cells] from each fluid cell's centre to the free surface, from its density (made with
/// the quadratic kernel): s = F^-1(rho / rho0), exact for a flat surface, so that a full top cell
/// of a resting tank gives 0.5 (its upper face). Non-fluid cells get 0.
template <class T, int dim>
std::vector<T> surface_distances(const MacGrid<T, dim>& mac, const std::vector<T>& rho, T rho0) {
    std::vector<T> s(mac.size(), T(0));
    parallel_ranges(mac.size(), 2048, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
            if (mac.label[i] == CellLabel::fluid) s[i] = T(inverse_quadratic_bspline_cdf(std::clamp(double(rho[i] / rho0), 0.0, 1.0)));
    });
    return s;
}

/// Fluid volume [m^dim]: per cell the liquid's share 1/2 + s (clamped to [0, 1]), s the distance
/// [cells] from the centre to the surface from its density, s = F^-1(min(1, rho / rho0)) (as in
/// surface_distances): a full cell counts 1, a flat surface through a cell its filled fraction, and a
/// region whose particles drifted apart still counts as occupied space (a sum of rho / rho0 would
/// only return the mass). Particles packed closer than at rest do not count extra, so drift in either
/// direction shows as a change.
template <class T, int dim>
double fluid_volume(const MacGrid<T, dim>& mac, const std::vector<T>& rho, T rho0) {
    double cell_volume = 1;
    for (int a = 0; a < dim; ++a) cell_volume *= double(mac.dx());
    double v = 0;
    for (std::size_t i = 0; i < mac.size(); ++i) {
        if (mac.label[i] == CellLabel::solid) continue;
        const double f = std::clamp(double(rho[i] / rho0), 0.0, 1.0);
        if (f <= 0) continue;
        v += std::clamp(0.5 + inverse_quadratic_bspline_cdf(f), 0.0, 1.0) * cell_volume;
    }
    return v;
}

}  // namespace matpoint
