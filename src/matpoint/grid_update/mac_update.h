#pragma once
/// (2) Grid update for the projection fluids, the parts around the solves: cell labels, solid
/// face velocities, gravity, velocity extrapolation into air, and the cell densities that the
/// volume correction reads.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "matpoint/colliders/collider.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// Labels: solid outside the domain and where a collider's signed distance at the cell centre is
/// negative; fluid where a particle is; air elsewhere. Then classifies the faces.
template <class T, int dim>
void label_cells(MacGrid<T, dim>& mac, const std::vector<Collider<dim>>& colliders, double t) {
    const auto& keys = mac.particle_cell_keys();
    for (std::size_t i = 0; i < mac.size(); ++i) {
        if (mac.label[i] == CellLabel::solid) continue;
        bool solid = false;
        for (const Collider<dim>& c : colliders)
            if (c.phi(mac.cell_centre(mac.coords(i)).template cast<double>(), t) < 0) solid = true;
        if (solid)
            mac.label[i] = CellLabel::solid;
        else if (std::binary_search(keys.begin(), keys.end(), mac.key_of(i)))
            mac.label[i] = CellLabel::fluid;
    }
    mac.classify_faces();
}

/// Wall faces get the solid's normal velocity: 0 on the domain walls, the collider's velocity at
/// the face centre for collider cells (u.n = u_solid.n).
template <class T, int dim>
void set_wall_velocities(MacGrid<T, dim>& mac, const std::vector<Collider<dim>>& colliders, double t) {
    for (int a = 0; a < dim; ++a)
        for (std::size_t i = 0; i < mac.size(); ++i) {
            if (mac.kind[a][i] != FaceKind::wall) continue;
            T u = T(0);
            const Vec<double, dim> xf = mac.face_centre(mac.coords(i), a).template cast<double>();
            for (const Collider<dim>& c : colliders)
                if (c.phi(xf, t) < 0.5 * double(mac.dx())) u = T(c.velocity_at(xf, t)[a]);
            mac.u[a][i] = u;
        }
}

/// Gravity on the fluid faces.
template <class T, int dim>
void apply_mac_gravity(MacGrid<T, dim>& mac, const Vec<T, dim>& g, T dt) {
    for (int a = 0; a < dim; ++a) {
        if (g[a] == T(0)) continue;
        for (std::size_t i = 0; i < mac.size(); ++i)
            if (mac.kind[a][i] == FaceKind::fluid) mac.u[a][i] += dt * g[a];
    }
}

/// Extrapolates face velocities from the known faces (`known` per component: fluid faces with
/// a value, and wall faces) to the others, `layers` rings outwards: each unknown face next to a
/// known one (same component, one face step along any axis) takes their average. Wall faces are
/// known from the start and keep the solid's velocity. Jacobi-style rings: the result does not depend on the cell order.
/// known: one std::vector<std::uint8_t> per component (std::array of dim), updated in place.
template <class T, int dim, class Known>
void extrapolate_velocities(MacGrid<T, dim>& mac, Known& known, int layers) {
    std::vector<T> next;
    std::vector<std::uint8_t> newly;
    for (int a = 0; a < dim; ++a) {
        auto& u = mac.u[a];
        auto& k = known[a];
        for (int layer = 0; layer < layers; ++layer) {
            next = u;
            newly.assign(mac.size(), 0);
            bool any = false;
            for (std::size_t i = 0; i < mac.size(); ++i) {
                if (k[i]) continue;
                T sum = T(0);
                int n = 0;
                for (int b = 0; b < dim; ++b)
                    for (int s = 0; s < 2; ++s) {
                        const std::int32_t j = mac.neighbour(i, b, s);
                        if (j >= 0 && k[std::size_t(j)]) {
                            sum += u[std::size_t(j)];
                            ++n;
                        }
                    }
                if (n > 0) {
                    next[i] = sum / T(n);
                    newly[i] = 1;
                    any = true;
                }
            }
            for (std::size_t i = 0; i < mac.size(); ++i)
                if (newly[i]) u[i] = next[i], k[i] = 1;
            if (!any) break;
        }
    }
}

/// Fluid density at the cell centres from the particle masses with the transfer kernel,
/// rho_c = sum_p w_cp m_p / dx^dim [kg/m^3], for every active cell.
template <class Kernel, class T, int dim>
std::vector<T> cell_densities(const MacGrid<T, dim>& mac, const ParticleSet<T, dim>& p) {
    std::vector<T> rho(mac.size(), T(0));
    T cell_volume = T(1);
    for (int a = 0; a < dim; ++a) cell_volume *= mac.dx();
    for (std::size_t i = 0; i < p.size(); ++i) {
        const Vec<T, dim> q = (p.x[i] - mac.domain_min()) / mac.dx() - Vec<T, dim>::Constant(T(0.5));
        const Stencil<Kernel, T, dim> s(q);
        for_each_stencil_offset<Kernel::support, dim>([&](const IVec<dim>& o) {
            const std::int32_t c = mac.find(s.base + o);
            if (c >= 0) rho[std::size_t(c)] += s.weight(o) * p.m[i];
        });
    }
    for (T& r : rho) r /= cell_volume;
    return rho;
}

/// Fluid volume [m^dim] as sum_c min(1, rho_c / rho0) dx^dim: particles packed closer than at
/// rest count as lost volume, which is what particle drift does to an incompressible liquid.
template <class T, int dim>
double fluid_volume(const MacGrid<T, dim>& mac, const std::vector<T>& rho, T rho0) {
    double cell_volume = 1;
    for (int a = 0; a < dim; ++a) cell_volume *= double(mac.dx());
    double v = 0;
    for (std::size_t i = 0; i < mac.size(); ++i)
        if (mac.label[i] != CellLabel::solid) v += std::min(1.0, double(rho[i] / rho0)) * cell_volume;
    return v;
}

}  // namespace matpoint
