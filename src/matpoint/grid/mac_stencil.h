#pragma once
/// Stencils on the lattices of the MAC grid (grid/mac_grid.h), shared by the MAC transfers, the
/// cell densities and the advection: the a-face lattice of velocity component a, and the lattice
/// of the cell centres.
#include <cstdint>
#include <utility>

#include "matpoint/grid/mac_grid.h"
#include "matpoint/kernels/bspline.h"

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

}  // namespace matpoint
