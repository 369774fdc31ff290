#pragma once
/// (3) G2P for the projection fluids: face velocities back to the particles.
///
///   v_pa = sum_f w_fp u_f                                        (PIC / APIC)
///   FLIP: v_pa = r (v_pa + sum_f w_fp (u_f - u_f^old)) + (1 - r) v_PIC,a
///   APIC: c_a = D^-1 sum_f w_fp u_f (x_f - x_p) (B-splines), sum_f u_f grad w_fp (linear),
///         stored as row a of C [Jiang et al. 2015, sec. 6]
#include <tbb/parallel_for.h>

#include "matpoint/core/settings.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid/mac_stencil.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particles/material_runs.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// G2P to the particles of the materials in `fluid`.
template <class Kernel, class T, int dim>
void mac_to_particles(const MacGrid<T, dim>& mac, const MaterialMask& fluid, const StepPlan<T, dim>& plan,
                      ParticleSet<T, dim>& p) {
    const bool flip = plan.transfer == Transfer::flip;
    const T r = plan.flip_ratio;
    const T inv_dx = T(1) / mac.dx();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size(), 256), [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            if (!fluid.contains(p.material[i])) continue;  // another solver's particle
            Mat<T, dim> C = Mat<T, dim>::Zero();
            Vec<T, dim> v = p.v[i];
            for (int a = 0; a < dim; ++a) {
                T v_pic = T(0), dv = T(0);
                Vec<T, dim> c = Vec<T, dim>::Zero();
                for_each_face_node<Kernel>(mac, p.x[i], a, [&](std::size_t f, T w, const Vec<T, dim>& offset, const IVec<dim>& o, const auto& s) {
                    const T uf = mac.u[a][f];
                    v_pic += w * uf;
                    if constexpr (Kernel::mls)
                        c += (w * uf) * offset;
                    else
                        c += uf * s.weight_gradient(o);
                    if (flip) dv += w * (uf - mac.u_old[a][f]);
                });
                c *= Kernel::mls ? T(Kernel::inertia_inverse) * inv_dx : inv_dx;
                C.row(a) = c.transpose();
                v[a] = flip ? r * (v[a] + dv) + (T(1) - r) * v_pic : v_pic;
            }
            p.v[i] = v;
            p.set_velocity_gradient(i, C);
        }
    });
}

}  // namespace matpoint
