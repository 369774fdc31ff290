#pragma once
/// (2) Grid update: momentum to velocity, body forces, boundary conditions.
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "matpoint/grid/sparse_grid.h"
#include "matpoint/step/plan.h"

namespace matpoint {

/// v_i = (mv)_i / m_i (+ dt g); for FLIP also the force-free v_i^old. Empty nodes get v = 0.
template <class T, int dim>
void apply_grid_forces(SparseGrid<T, dim>& grid, const StepPlan<T, dim>& plan, T dt) {
    auto& mass = grid.mass();
    auto& v = grid.velocity();
    auto& v_old = grid.old_velocity();
    const bool keep_old = plan.keep_old_velocity;
    const Vec<T, dim> dv = plan.apply_gravity ? Vec<T, dim>(dt * plan.gravity) : Vec<T, dim>::Zero();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mass.size(), 4096), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            if (mass[i] > T(0)) {
                const T inv_m = T(1) / mass[i];
                v[i] = v[i] * inv_m + dv;
                if (keep_old) v_old[i] *= inv_m;
            } else {
                v[i].setZero();
                if (keep_old) v_old[i].setZero();
            }
        }
    });
}

/// Velocity of a node in contact with a wall of inward unit normal n (axis-aligned).
/// sticky: v = 0. slip: v.n = 0. separate: v.n = 0 only where v.n < 0 (moving into the wall).
/// Coulomb friction mu for slip/separate while in contact: the tangential speed drops by mu |v.n|,
/// never reversing: v_t <- v_t max(0, 1 - mu |v.n| / |v_t|).
template <class T, int dim>
inline void wall_velocity(Vec<T, dim>& v, int axis, T sign, BoundaryMode mode, T friction) {
    if (mode == BoundaryMode::sticky) {
        v.setZero();
        return;
    }
    const T vn = sign * v[axis];  // component along the inward normal
    if (mode == BoundaryMode::separate && vn >= T(0)) return;
    v[axis] = T(0);
    if (friction > T(0)) {
        const T vt = v.norm();
        if (vt > T(0)) v *= std::max(T(0), T(1) - friction * std::abs(vn) / vt);
    }
}

/// Domain walls. The wall nodes are only those on or beyond a wall (x_i <= min or x_i >= max per
/// axis): one layer of nodes, the thinnest band the kernel allows, since the wall node itself must
/// stop the normal flow and particles are kept inside [min, max]. A thicker band (3 layers, as in
/// many codes) measurably slows a dam-break front running along the floor: on
/// scenes/dam_break_2d.json the front at t = 0.3 s is at 0.801 m with one layer, 0.782 m with three.
template <class T, int dim>
void apply_boundary_conditions(SparseGrid<T, dim>& grid, const StepPlan<T, dim>& plan) {
    const Domain<T, dim>& d = plan.domain;
    IVec<dim> lo, hi;  // wall node indices: g <= lo or g >= hi
    for (int a = 0; a < dim; ++a) {
        lo[a] = int(std::floor((d.min[a] - grid.origin()[a]) * grid.inv_dx() + T(1e-6)));
        hi[a] = int(std::ceil((d.max[a] - grid.origin()[a]) * grid.inv_dx() - T(1e-6)));
    }
    auto& v = grid.velocity();
    const auto& mass = grid.mass();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, grid.block_count(), 16), [&](const auto& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
            // Skip blocks that touch no wall.
            const IVec<dim>& bc = grid.block_coords(b);
            bool near = false;
            for (int a = 0; a < dim; ++a) {
                const int g0 = bc[a] * SparseGrid<T, dim>::block_width;
                const int g1 = g0 + SparseGrid<T, dim>::block_width - 1;
                near = near || g0 <= lo[a] || g1 >= hi[a];
            }
            if (!near) continue;
            for (int l = 0; l < SparseGrid<T, dim>::nodes_per_block; ++l) {
                const std::size_t i = b * SparseGrid<T, dim>::nodes_per_block + std::size_t(l);
                if (mass[i] <= T(0)) continue;
                const IVec<dim> g = grid.node_coords(i);
                for (int a = 0; a < dim; ++a) {
                    if (g[a] <= lo[a]) wall_velocity<T, dim>(v[i], a, T(1), d.boundary, d.friction);
                    if (g[a] >= hi[a]) wall_velocity<T, dim>(v[i], a, T(-1), d.boundary, d.friction);
                }
            }
        }
    });
}

}  // namespace matpoint
