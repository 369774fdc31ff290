#pragma once
/// One-way coupling of projection fluids and MPM bodies (`solver.coupling: "one_way"`, for
/// comparison with the two-way solve of two_way_coupling.h): the MPM step runs first, then the
/// fluid's, in which the cells holding an MPM particle are solid and their wall faces move with
/// the MPM grid velocity after its grid update (u.n = u_solid.n). The liquid does not push back
/// (no buoyancy, no drag on the bodies). Simulation::step_mixed orders the two.
#include <cstdint>
#include <vector>

#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid/mac_stencil.h"
#include "matpoint/grid/sparse_grid.h"
#include "matpoint/particles/material_runs.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// The MPM bodies as seen by the fluid's step.
template <class T, int dim>
struct MpmBodiesAsWalls {
    const SparseGrid<T, dim>& grid;  ///< the MPM grid after its grid update
    const MaterialMask& mpm;         ///< the MPM solver's materials

    /// Cells holding an MPM particle become solid (faces reclassified); per cell, whether it did.
    std::vector<char> mark_solid_cells(MacGrid<T, dim>& mac, const ParticleSet<T, dim>& p) const {
        std::vector<char> solid(mac.size(), 0);
        for (std::size_t i = 0; i < p.size(); ++i) {
            if (!mpm.contains(p.material[i])) continue;
            const std::int32_t c = mac.find(mac.cell_of(p.x[i]));
            if (c >= 0) mac.label[std::size_t(c)] = CellLabel::solid, solid[std::size_t(c)] = 1;
        }
        mac.classify_faces();
        return solid;
    }

    /// Wall faces next to those cells take the normal velocity of the MPM grid nodes of that face
    /// (MAC cell corners are MPM nodes: node = cell + the sparse grid's padding), averaged over its
    /// 2^(dim-1) corners.
    void set_wall_velocities(MacGrid<T, dim>& mac, const std::vector<char>& solid) const {
        for (int a = 0; a < dim; ++a)
            for (std::size_t i = 0; i < mac.size(); ++i) {
                if (mac.kind[a][i] != FaceKind::wall) continue;
                const std::int32_t lo = mac.neighbour(i, a, 0);
                if (!solid[i] && !(lo >= 0 && solid[std::size_t(lo)])) continue;
                T u = T(0);
                int n = 0;
                for (const IVec<dim>& node : face_corner_nodes(mac, i, a, SparseGrid<T, dim>::padding))
                    u += grid.node_velocity(node)[a], ++n;
                mac.u[a][i] = u / T(n);
            }
    }
};

}  // namespace matpoint
