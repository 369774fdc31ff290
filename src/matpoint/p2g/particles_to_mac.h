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
#include <vector>

#include "matpoint/core/settings.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid/mac_stencil.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particles/material_runs.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// Scatters mass and momentum of the particles of the materials in `fluid` to the faces; the face
/// velocities become momentum / mass where mass > 0 (0 elsewhere), and weight keeps the mass.
template <class Kernel, class T, int dim>
void particles_to_mac(const ParticleSet<T, dim>& p, const MaterialMask& fluid, const StepPlan<T, dim>& plan,
                      MacGrid<T, dim>& mac) {
    const bool apic = plan.transfer == Transfer::apic;
    const T dx = mac.dx();
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (!fluid.contains(p.material[i])) continue;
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
