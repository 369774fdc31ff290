#pragma once
/// (4) Particle update for the projection fluids: positions move through the divergence-free
/// MAC velocity field, interpolated per component with multilinear weights on its face lattice,
/// by forward Euler, the midpoint rule (RK2) or classical RK4; then kept inside the domain and
/// out of the colliders (collide_particle). window_velocity is the fast path of mac_velocity (the
/// reference), tested against it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/colliders/collide_particle.h"
#include "matpoint/colliders/collider.h"
#include "matpoint/core/settings.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid/mac_stencil.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particle_update/particle_checks.h"
#include "matpoint/particles/material_runs.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// The face field u (one array per component, on mac's cells) at x [m/s], multilinear per
/// component (faces that are not active count 0).
template <class T, int dim, class Faces>
Vec<T, dim> mac_velocity(const MacGrid<T, dim>& mac, const Faces& u, const Vec<T, dim>& x) {
    Vec<T, dim> v = Vec<T, dim>::Zero();
    for (int a = 0; a < dim; ++a)
        for_each_face_node<LinearKernel>(mac, x, a, [&](std::size_t f, T w, const Vec<T, dim>&, const IVec<dim>&, const auto&) {
            v[a] += w * u[a][f];
        });
    return v;
}

/// mac_velocity for a point of one of mac's blocks from the block's dense window copy of u
/// (`near`, WindowFaces), in scalars (falls back to the look-up in u where the stencil leaves the
/// window).
template <class T, int dim, class Faces>
Vec<T, dim> window_velocity(const MacGrid<T, dim>& mac, const MacWindow<dim>& window, const WindowFaces<T, dim>& near,
                            const Faces& u, const Vec<T, dim>& x) {
    constexpr int Wd = MacWindow<dim>::width;
    const MacStencils<LinearKernel, T, dim> s(mac, x);
    Vec<T, dim> v;
    for (int a = 0; a < dim; ++a) {
        const int k0 = s.window_start(window, a);
        if (k0 < 0) return mac_velocity(mac, u, x);
        const T* ua = near.v[std::size_t(a)].data() + k0;
        const T f0 = s.fraction(a, 0), f1 = s.fraction(a, 1);
        auto row = [&](int k) { return (T(1) - f0) * ua[k] + f0 * ua[k + 1]; };
        T sum = (T(1) - f1) * row(0) + f1 * row(Wd);
        if constexpr (dim == 3) {
            const T f2 = s.fraction(a, 2);
            sum = (T(1) - f2) * sum + f2 * ((T(1) - f1) * row(Wd * Wd) + f1 * row(Wd * Wd + Wd));
        }
        v[a] = sum;
    }
    return v;
}

/// Moves the particles whose positions mac was rebuilt from (ids[k]: the particle of position k,
/// nullptr: k itself), block by block in parallel, by dt through the face field u (mac.u, plus the
/// volume correction where one runs). Checks the new state
/// (particle_checks.h) and returns the first failure, the energy sums and max |v_p|. There is no
/// domain-exit check here: the positions follow a finite field sampled inside the walls (the
/// volume correction's part can carry a particle a cell past a wall in one step, and is meant
/// to), so a non-finite position or velocity is the failure that can happen.
template <class T, int dim, class Faces>
ParticleCheck advect_particles(ParticleSet<T, dim>& p, const std::vector<Material<T, dim>>& materials,
                               const MacGrid<T, dim>& mac, const Faces& u, const StepPlan<T, dim>& plan,
                               const std::vector<Collider<dim>>& colliders, Advection scheme, double t, T dt,
                               const std::uint32_t* ids) {
    const Domain<T, dim>& domain = plan.domain;
    // Keep particles a hair inside the walls so that they stay in the domain's cells.
    const T inset = T(1e-4) * mac.dx();
    const Vec<T, dim> lo = domain.min + Vec<T, dim>::Constant(inset), hi = domain.max - Vec<T, dim>::Constant(inset);
    auto clamp = [&](const Vec<T, dim>& x) { return Vec<T, dim>(x.cwiseMax(lo).cwiseMin(hi)); };
    std::vector<ChunkCheck<T, dim>> checks(mac.block_count());
    for_each_position_block(mac, [&](std::size_t b, const MacWindow<dim>& window, const std::uint32_t* first,
                                     const std::uint32_t* last) {
        WindowFaces<T, dim> near;
        near.load(window, u);
        auto vel = [&](const Vec<T, dim>& x) { return window_velocity(mac, window, near, u, clamp(x)); };
        ChunkCheck<T, dim>& check = checks[b];
        RunSums<T, dim> sums;
        for (const std::uint32_t* k = first; k != last; ++k) {
            const std::size_t i = ids ? ids[*k] : *k;
            const Vec<T, dim> x0 = p.x[i];
            Vec<T, dim> x;
            switch (scheme) {
                case Advection::euler: x = x0 + dt * vel(x0); break;
                case Advection::rk2: x = x0 + dt * vel(x0 + T(0.5) * dt * vel(x0)); break;
                case Advection::rk4: {
                    const Vec<T, dim> k1 = vel(x0);
                    const Vec<T, dim> k2 = vel(x0 + T(0.5) * dt * k1);
                    const Vec<T, dim> k3 = vel(x0 + T(0.5) * dt * k2);
                    const Vec<T, dim> k4 = vel(x0 + dt * k3);
                    x = x0 + (dt / T(6)) * (k1 + T(2) * k2 + T(2) * k3 + k4);
                    break;
                }
            }
            if (!std::isfinite(p.v[i].squaredNorm())) {
                check.fail(i, ParticleFault::velocity);
                continue;
            }
            if (!x.allFinite()) {
                check.fail(i, ParticleFault::position);
                continue;
            }
            if (!colliders.empty())
                check.collider_work += double(p.m[i]) * collide_particle(colliders, t, double(dt), x0, x, p.v[i]);
            p.x[i] = clamp(x);
            sums.add(p.m[i], p.x[i], p.v[i], plan.gravity);
        }
        sums.into(check);
    });
    return combine_checks(checks, p, materials);
}

}  // namespace matpoint
