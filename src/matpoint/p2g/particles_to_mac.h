#pragma once
/// (1) P2G for the projection fluids: particle velocities to the faces of the MAC grid.
///
/// Component a lives on the lattice of a-faces, at domain.min + (g + 1/2 - e_a/2) dx; each
/// component has its own stencil (the kernel evaluated at the particle's position in that
/// lattice). APIC carries one affine vector per component, the row c_a of C [Jiang et al. 2015,
/// sec. 6]:
///   m_f = sum_p w_fp m_p,   (m u)_f = sum_p w_fp m_p (v_pa + c_a . (x_f - x_p))
/// The scatter runs serially in storage order: deterministic, and cheap next to the pressure solve.
#include <cstdint>
#include <utility>
#include <vector>

#include "matpoint/grid/mac_grid.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particles/particle_set.h"
#include "matpoint/step/plan.h"

namespace matpoint {

/// Position of x in the lattice of a-faces, in cells: face g of that lattice sits at integer g.
template <class T, int dim>
Vec<T, dim> face_lattice_position(const MacGrid<T, dim>& mac, const Vec<T, dim>& x, int a) {
    Vec<T, dim> q = (x - mac.domain_min()) / mac.dx() - Vec<T, dim>::Constant(T(0.5));
    q[a] += T(0.5);
    return q;
}

/// Calls f(cell index, w, (x_i - x_p)/dx, offset o, stencil) for the stencil nodes of a point at
/// q in a lattice of the MAC grid whose node g is stored with cell g (the a-faces, or the cell
/// centres). One binary search finds the stencil's first cell, the neighbour table the others
/// (cells that are not active are skipped; rebuild's reach makes them not occur).
template <class Kernel, class T, int dim, class F>
void for_each_lattice_node(const MacGrid<T, dim>& mac, const Vec<T, dim>& q, F&& f) {
    constexpr int S = Kernel::support;
    const Stencil<Kernel, T, dim> s(q);
    auto step = [&](std::int32_t c, int axis) { return c >= 0 ? mac.neighbour(std::size_t(c), axis, 1) : -1; };
    auto visit = [&](std::int32_t c, const IVec<dim>& o) {
        if (c >= 0) f(std::size_t(c), s.weight(o), s.offset(o), o, s);
    };
    std::int32_t ck = mac.find(s.base);
    if constexpr (dim == 2) {
        for (int j = 0; j < S; ++j, ck = step(ck, 1)) {
            std::int32_t c = ck;
            for (int i = 0; i < S; ++i, c = step(c, 0)) visit(c, IVec<2>(i, j));
        }
    } else {
        for (int k = 0; k < S; ++k, ck = step(ck, 2)) {
            std::int32_t cj = ck;
            for (int j = 0; j < S; ++j, cj = step(cj, 1)) {
                std::int32_t c = cj;
                for (int i = 0; i < S; ++i, c = step(c, 0)) visit(c, IVec<3>(i, j, k));
            }
        }
    }
}

/// The stencil nodes of velocity component a of a particle at x (see for_each_lattice_node).
template <class Kernel, class T, int dim, class F>
void for_each_face_node(const MacGrid<T, dim>& mac, const Vec<T, dim>& x, int a, F&& f) {
    for_each_lattice_node<Kernel>(mac, face_lattice_position(mac, x, a), std::forward<F>(f));
}

/// Scatters mass and momentum of the (fluid) particles to the faces; the face
/// velocities become momentum / mass where mass > 0 (0 elsewhere), and weight keeps the mass.
template <class Kernel, class T, int dim>
void particles_to_mac(const ParticleSet<T, dim>& p, const StepPlan<T, dim>& plan, MacGrid<T, dim>& mac) {
    const bool apic = plan.transfer == Transfer::apic;
    const T dx = mac.dx();
    const std::vector<char>& fluid = plan.projection_material;  // empty: every particle is fluid
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (!fluid.empty() && !fluid[std::size_t(p.material[i])]) continue;
        const T mp = p.m[i];
        for (int a = 0; a < dim; ++a) {
            const Vec<T, dim> c = apic ? Vec<T, dim>(p.C[i].row(a).transpose()) : Vec<T, dim>::Zero();  // APIC stores C
            for_each_face_node<Kernel>(mac, p.x[i], a, [&](std::size_t f, T w, const Vec<T, dim>& offset, const IVec<dim>&, const auto&) {
                T va = p.v[i][a];
                if (apic) va += dx * c.dot(offset);
                mac.weight[a][f] += w * mp;
                mac.u[a][f] += w * mp * va;
            });
        }
    }
    for (int a = 0; a < dim; ++a)
        for (std::size_t f = 0; f < mac.size(); ++f)
            mac.u[a][f] = mac.weight[a][f] > T(0) ? mac.u[a][f] / mac.weight[a][f] : T(0);
}

}  // namespace matpoint
