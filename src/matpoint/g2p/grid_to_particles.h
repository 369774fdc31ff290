#pragma once
/// (3) G2P: particle velocity and velocity gradient from the grid.
///
///   v_PIC = sum_i w_ip v_i,      C_p = grad v_p = sum_i v_i g_ip^T                 [1/s]
///   PIC:  v_p = v_PIC
///   FLIP: v_p = r (v_p + sum_i w_ip (v_i - v_i^old)) + (1 - r) v_PIC,  r = flip_ratio
///   APIC: v_p = v_PIC, and C_p is the affine matrix carried to the next P2G [Jiang et al. 2015]
/// For quadratic/cubic B-splines C_p = D^-1 sum_i w_ip v_i (x_i - x_p)^T = B_p D_p^-1.
#include <array>
#include <utility>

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
    const std::vector<char>& skip = plan.projection_material;
    constexpr int WS = window_size<Kernel, dim>();
    constexpr int W = window_width<Kernel>();
    constexpr int S = Kernel::support;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size()), [&](const tbb::blocked_range<std::size_t>& range) {
        // The block's window of node velocities (and their change, for FLIP), gathered once.
        std::array<Vec<T, dim>, WS> wv;
        std::array<Vec<T, dim>, flip ? WS : 1> wdv;
        for (std::size_t pb = range.begin(); pb != range.end(); ++pb) {
            grid.template for_each_window_node<Kernel>(pb, [&](int l, std::size_t n) {
                wv[l] = v[n];
                if constexpr (flip) wdv[l] = v[n] - v_old[n];
            });
            for (std::uint32_t i = blocks[pb].begin; i < blocks[pb].end; ++i) {
                if (!skip.empty() && skip[std::size_t(p.material[i])]) continue;  // projection fluid
                const Stencil<Kernel, T, dim> s(grid.to_grid(p.x[i]));
                Vec<T, dim> v_pic = Vec<T, dim>::Zero();
                Vec<T, dim> dv = Vec<T, dim>::Zero();
                Mat<T, dim> C = Mat<T, dim>::Zero();
                if constexpr (Kernel::mls) {
                    // Separable sums over the rows of the stencil (x fastest): with integer offsets o,
                    // B = sum w v o^T, and sum w v (x_i - x_p)^T / dx = B - v_pic frac^T.
                    const int base = grid.window_index(pb, s);
                    auto row = [&](int l, T wr) {
                        Vec<T, dim> rv = s.w[0][0] * wv[l], rvi = Vec<T, dim>::Zero();
                        if constexpr (flip) dv += (wr * s.w[0][0]) * wdv[l];
                        for (int a = 1; a < S; ++a) {
                            const Vec<T, dim> t = s.w[0][a] * wv[l + a];
                            rv += t;
                            rvi += T(a) * t;
                            if constexpr (flip) dv += (wr * s.w[0][a]) * wdv[l + a];
                        }
                        return std::pair<Vec<T, dim>, Vec<T, dim>>(wr * rv, wr * rvi);
                    };
                    if constexpr (dim == 2) {
                        for (int j = 0; j < S; ++j) {
                            const auto [rv, rvi] = row(base + j * W, s.w[1][j]);
                            v_pic += rv;
                            C.col(0) += rvi;
                            C.col(1) += T(j) * rv;
                        }
                    } else {
                        for (int k = 0; k < S; ++k)
                            for (int j = 0; j < S; ++j) {
                                const auto [rv, rvi] = row(base + (k * W + j) * W, s.w[1][j] * s.w[2][k]);
                                v_pic += rv;
                                C.col(0) += rvi;
                                C.col(1) += T(j) * rv;
                                C.col(2) += T(k) * rv;
                            }
                    }
                    C -= v_pic * s.frac.transpose();
                    C *= T(Kernel::inertia_inverse) * inv_dx;
                } else {
                    grid.for_each_window_stencil_node(pb, s, [&](int l, T w, const Vec<T, dim>&, const IVec<dim>& o) {
                        const Vec<T, dim> vn = wv[l];
                        v_pic += w * vn;
                        const Vec<T, dim> g = s.weight_gradient(o);
                        for (int b = 0; b < dim; ++b) C.col(b) += vn * g[b];
                        if constexpr (flip) dv += w * wdv[l];
                    });
                    C *= inv_dx;
                }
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
