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

#include "matpoint/core/pack4.h"
#include "matpoint/grid/sparse_grid.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/core/settings.h"
#include "matpoint/particles/material_runs.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// Flip: the FLIP blend (compile-time, so that the node loop carries no flag). Path: the packed
/// stencil sums (B-splines), or the per-node reference. Only the particles of the materials in
/// `mpm` are gathered to.
template <class Kernel, bool Flip, TransferPath Path, class T, int dim>
void grid_to_particles(const SparseGrid<T, dim>& grid, const MaterialMask& mpm, const StepPlan<T, dim>& plan,
                       ParticleSet<T, dim>& p) {
    const T inv_dx = grid.inv_dx();
    constexpr bool flip = Flip;
    const T r = plan.flip_ratio;
    const auto& v = grid.velocity();
    const auto& v_old = grid.old_velocity();
    const auto& blocks = grid.particle_blocks();
    const bool with_C = p.stores_C();  // else only tr C (particle_set.h)
    constexpr int WS = window_size<Kernel, dim>();
    constexpr int W = window_width<Kernel>();
    constexpr int S = Kernel::support;
    using P4 = Pack4<T>;
    // A window node's velocity as a pack: in 2D (v, v), so that one multiply-add per node sums
    // w v in the first lane pair and a w v in the second; in 3D (v, 0).
    auto node_pack = [](const Vec<T, dim>& u) {
        if constexpr (dim == 2)
            return pack_twice<T>(u);
        else
            return pack<T, dim>(u);
    };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size()), [&](const tbb::blocked_range<std::size_t>& range) {
        // The block's window of node velocities (and their change, for FLIP), gathered once.
        std::array<P4, WS> wv;
        std::array<P4, flip ? WS : 1> wdv;
        for (std::size_t pb = range.begin(); pb != range.end(); ++pb) {
            grid.template for_each_window_node<Kernel>(pb, [&](int l, std::size_t n) {
                wv[l] = node_pack(v[n]);
                if constexpr (flip) wdv[l] = pack<T, dim>(Vec<T, dim>(v[n] - v_old[n]));
            });
            for (std::uint32_t i = blocks[pb].begin; i < blocks[pb].end; ++i) {
                if (!mpm.contains(p.material[i])) continue;  // another solver's particle
                const Stencil<Kernel, T, dim> s(grid.to_grid(p.x[i]));
                Vec<T, dim> v_pic, dv = Vec<T, dim>::Zero();
                if constexpr (Kernel::mls && Path == TransferPath::packed) {
                    // Separable sums over the rows of the stencil (x fastest): with integer offsets o,
                    // B = sum w v o^T, and C = D^-1 sum w v (x_i - x_p)^T = D^-1 dx (B - v_pic frac^T).
                    // C is formed in packs and written once: an Eigen C written element by element
                    // and then read as vectors stalls on store forwarding (a third of the loop's
                    // time, measured).
                    const T scale = T(Kernel::inertia_inverse) * inv_dx;
                    const int base = grid.window_index(pb, s);
                    P4 dvs{};  // FLIP: sum w (v - v_old)
                    auto row_change = [&](int l) {
                        P4 d = s.w[0][0] * wdv[l];
                        for (int c = 1; c < S; ++c) d += s.w[0][c] * wdv[l + c];
                        return d;
                    };
                    (void)row_change;  // unused without FLIP
                    if constexpr (dim == 2) {
                        std::array<P4, S> wx;  // (w_a, w_a, a w_a, a w_a)
                        for (int c = 0; c < S; ++c) {
                            const T w = s.w[0][c];
                            wx[c] = P4{w, w, T(c) * w, T(c) * w};
                        }
                        P4 sum0{}, sum1{};  // (sum w v, sum w o_x v), (sum w o_y v, -)
                        for (int j = 0; j < S; ++j) {
                            const int l = base + j * W;
                            P4 acc = wx[0] * wv[l];
                            for (int c = 1; c < S; ++c) acc += wx[c] * wv[l + c];
                            const T wr = s.w[1][j];
                            sum0 += wr * acc;
                            sum1 += (T(j) * wr) * acc;
                            if constexpr (flip) dvs += wr * row_change(l);
                        }
                        v_pic = unpack<T, dim>(sum0);
                        const P4 B{sum0[2], sum0[3], sum1[0], sum1[1]};  // (B.col(0), B.col(1))
                        const P4 V{sum0[0], sum0[1], sum0[0], sum0[1]};
                        const P4 f{s.frac[0], s.frac[0], s.frac[1], s.frac[1]};
                        const P4 C = scale * (B + (-V) * f);
                        if (with_C)
                            store(C, p.C[i].data());  // column-major: the lanes' order
                        else
                            p.div_v[i] = C[0] + C[3];
                    } else {
                        P4 vp{}, c0{}, c1{}, c2{};
                        for (int k = 0; k < S; ++k)
                            for (int j = 0; j < S; ++j) {
                                const int l = base + (k * W + j) * W;
                                P4 rv = s.w[0][0] * wv[l], rvi{};
                                for (int c = 1; c < S; ++c) {
                                    const P4 t = s.w[0][c] * wv[l + c];
                                    rv += t;
                                    rvi += T(c) * t;
                                }
                                const T wr = s.w[1][j] * s.w[2][k];
                                vp += wr * rv;
                                c0 += wr * rvi;
                                c1 += (T(j) * wr) * rv;
                                c2 += (T(k) * wr) * rv;
                                if constexpr (flip) dvs += wr * row_change(l);
                            }
                        v_pic = unpack<T, dim>(vp);
                        const P4 k0 = scale * (c0 + (-s.frac[0]) * vp), k1 = scale * (c1 + (-s.frac[1]) * vp),
                                 k2 = scale * (c2 + (-s.frac[2]) * vp);
                        if (with_C) {
                            p.C[i].col(0) = unpack<T, dim>(k0);
                            p.C[i].col(1) = unpack<T, dim>(k1);
                            p.C[i].col(2) = unpack<T, dim>(k2);
                        } else {
                            p.div_v[i] = k0[0] + k1[1] + k2[2];
                        }
                    }
                    if constexpr (flip) dv = unpack<T, dim>(dvs);
                } else {
                    v_pic.setZero();
                    Mat<T, dim> C = Mat<T, dim>::Zero();
                    grid.for_each_window_stencil_node(pb, s, [&](int l, T w, const Vec<T, dim>&, const IVec<dim>& o) {
                        const Vec<T, dim> vn = unpack<T, dim>(wv[l]);
                        v_pic += w * vn;
                        const Vec<T, dim> g = s.gradient_weight(o);
                        for (int b = 0; b < dim; ++b) C.col(b) += vn * g[b];
                        if constexpr (flip) dv += w * unpack<T, dim>(wdv[l]);
                    });
                    C *= inv_dx;
                    p.set_velocity_gradient(i, C);
                }
                if constexpr (flip)
                    p.v[i] = r * (p.v[i] + dv) + (T(1) - r) * v_pic;
                else
                    p.v[i] = v_pic;
            }
        }
    });
}

}  // namespace matpoint

namespace matpoint {

/// G2P to the particles of the materials in `mpm` from the grid of this step.
template <class Kernel, TransferPath Path = TransferPath::packed, class T, int dim>
void grid_to_particles(const SparseGrid<T, dim>& grid, const MaterialMask& mpm, const StepPlan<T, dim>& plan,
                       ParticleSet<T, dim>& p) {
    if (plan.transfer == Transfer::flip)
        grid_to_particles<Kernel, true, Path>(grid, mpm, plan, p);
    else
        grid_to_particles<Kernel, false, Path>(grid, mpm, plan, p);
}

}  // namespace matpoint
