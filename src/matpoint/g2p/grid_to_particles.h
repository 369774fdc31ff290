#pragma once
/// (3) G2P: particle velocity and velocity gradient from the grid.
///
///   v_PIC = sum_i w_ip v_i,      C_p = grad v_p = sum_i v_i g_ip^T                 [1/s]
///   PIC:  v_p = v_PIC
///   FLIP: v_p = r (v_p + sum_i w_ip (v_i - v_i^old)) + (1 - r) v_PIC,  r = flip_ratio
///   APIC: v_p = v_PIC, and C_p is the affine matrix carried to the next P2G [Jiang et al. 2015]
/// For quadratic/cubic B-splines C_p = D^-1 sum_i w_ip v_i (x_i - x_p)^T = B_p D_p^-1.
#include <tbb/parallel_for.h>

#include "matpoint/grid/sparse_grid.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particles/particle_set.h"
#include "matpoint/step/plan.h"

namespace matpoint {

/// Flip: the FLIP blend (compile-time, so that the node loop carries no flag).
template <class Kernel, bool Flip, class T, int dim>
void grid_to_particles(const SparseGrid<T, dim>& grid, const StepPlan<T, dim>& plan, ParticleSet<T, dim>& p) {
    const T inv_dx = grid.inv_dx();
    constexpr bool flip = Flip;
    const T r = plan.flip_ratio;
    const auto& v = grid.velocity();
    const auto& v_old = grid.old_velocity();
    const auto& blocks = grid.particle_blocks();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size()), [&](const auto& range) {
        for (std::size_t pb = range.begin(); pb != range.end(); ++pb) {
            for (std::uint32_t i = blocks[pb].begin; i < blocks[pb].end; ++i) {
                const Stencil<Kernel, T, dim> s(grid.to_grid(p.x[i]));
                Vec<T, dim> v_pic = Vec<T, dim>::Zero();
                Vec<T, dim> dv = Vec<T, dim>::Zero();
                Mat<T, dim> C = Mat<T, dim>::Zero();
                // B = sum_i v_i g^T; for the MLS kernels g = w (x_i - x_p)/dx, scaled by D^-1 dx once below.
                grid.for_each_stencil_node(pb, s, [&](std::size_t n, T w, const Vec<T, dim>& offset, const IVec<dim>& o) {
                    const Vec<T, dim> vn = v[n];
                    const Vec<T, dim> wv = w * vn;
                    v_pic += wv;
                    if constexpr (Kernel::mls) {
                        for (int b = 0; b < dim; ++b) C.col(b) += wv * offset[b];
                    } else {
                        const Vec<T, dim> g = s.weight_gradient(o);
                        for (int b = 0; b < dim; ++b) C.col(b) += vn * g[b];
                    }
                    if constexpr (flip) dv += w * (vn - v_old[n]);
                });
                C *= Kernel::mls ? T(Kernel::inertia_inverse) * inv_dx : inv_dx;
                if constexpr (flip)
                    p.v[i] = r * (p.v[i] + dv) + (T(1) - r) * v_pic;
                else
                    p.v[i] = v_pic;
                p.C[i] = C;
            }
        }
    });
}

}  // namespace matpoint

namespace matpoint {

template <class Kernel, class T, int dim>
void grid_to_particles(const SparseGrid<T, dim>& grid, const StepPlan<T, dim>& plan, ParticleSet<T, dim>& p) {
    if (plan.transfer == Transfer::flip)
        grid_to_particles<Kernel, true>(grid, plan, p);
    else
        grid_to_particles<Kernel, false>(grid, plan, p);
}

}  // namespace matpoint
