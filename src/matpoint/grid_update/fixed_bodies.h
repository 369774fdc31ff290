#pragma once
/// (2) Fixed bodies (`"fixed": true`): bodies held in place, obstacles made of particles. Every
/// grid node in the kernel stencil of a fixed body's particle is held at rest after the grid
/// forces, so that G2P gives the body's particles v = 0 and grad v = 0: they neither move nor
/// deform, and their stress stays zero. A projection liquid sees the held nodes as a wall in the
/// coupled pressure solve (two_way_coupling.h), which reports the liquid's force on each body.
#include <cstdint>
#include <vector>

#include "matpoint/grid/sparse_grid.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// Holds the nodes of the fixed bodies (fixed: per body) at rest; returns per node (storage
/// order) the fixed body holding it, -1 for none (where two share a node, the lower index).
template <class Kernel, class T, int dim>
std::vector<std::int32_t> hold_fixed_nodes(SparseGrid<T, dim>& grid, const ParticleSet<T, dim>& p,
                                           const std::vector<char>& fixed, bool keep_old) {
    constexpr int S = Kernel::support;
    int stencil_nodes = 1;
    for (int a = 0; a < dim; ++a) stencil_nodes *= S;
    std::vector<std::int32_t> holder(grid.node_count(), -1);
    for (std::size_t i = 0; i < p.size(); ++i) {
        const std::int32_t b = p.body[i];
        if (!fixed[std::size_t(b)]) continue;
        const Stencil<Kernel, T, dim> s(grid.to_grid(p.x[i]));
        IVec<dim> o = IVec<dim>::Zero();
        for (int k = 0; k < stencil_nodes; ++k) {
            int r = k;
            for (int a = 0; a < dim; ++a) o[a] = r % S, r /= S;
            if (!(s.weight(o) > T(0))) continue;
            const std::int64_t n = grid.node_index(s.base + o);
            if (n < 0) continue;
            std::int32_t& h = holder[std::size_t(n)];
            if (h < 0 || b < h) h = b;
        }
    }
    for (std::size_t n = 0; n < holder.size(); ++n) {
        if (holder[n] < 0) continue;
        grid.velocity()[n].setZero();
        if (keep_old) grid.old_velocity()[n].setZero();
    }
    return holder;
}

}  // namespace matpoint
