#pragma once
/// (4) Particle update for the projection fluids: positions move through the divergence-free
/// MAC velocity field, interpolated per component with multilinear weights on its face lattice,
/// by forward Euler, the midpoint rule (RK2) or classical RK4; then kept inside the domain and
/// out of the colliders (collide_particle).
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

/// Moves the particles of the materials in `fluid` by dt through the face field u (mac.u, plus the
/// volume correction where one runs). Checks the new state
/// (particle_checks.h) and returns the first failure, the energy sums and max |v_p|. There is no
/// domain-exit check here: the positions follow a finite field sampled inside the walls (the
/// volume correction's part can carry a particle a cell past a wall in one step, and is meant
/// to), so a non-finite position or velocity is the failure that can happen.
template <class T, int dim, class Faces>
ParticleCheck advect_particles(ParticleSet<T, dim>& p, const std::vector<Material<T, dim>>& materials,
                               const MacGrid<T, dim>& mac, const Faces& u, const StepPlan<T, dim>& plan,
                               const std::vector<Collider<dim>>& colliders, Advection scheme, double t, T dt,
                               const MaterialMask& fluid = {}) {
    const Domain<T, dim>& domain = plan.domain;
    // Keep particles a hair inside the walls so that they stay in the domain's cells.
    const T inset = T(1e-4) * mac.dx();
    const Vec<T, dim> lo = domain.min + Vec<T, dim>::Constant(inset), hi = domain.max - Vec<T, dim>::Constant(inset);
    auto clamp = [&](const Vec<T, dim>& x) { return Vec<T, dim>(x.cwiseMax(lo).cwiseMin(hi)); };
    auto vel = [&](const Vec<T, dim>& x) { return mac_velocity(mac, u, clamp(x)); };
    constexpr std::size_t chunk_size = 1024;
    std::vector<ChunkCheck<T, dim>> checks((p.size() + chunk_size - 1) / chunk_size);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, checks.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t chunk = r.begin(); chunk != r.end(); ++chunk) {
            ChunkCheck<T, dim>& check = checks[chunk];
            RunSums<T, dim> sums;
            const std::size_t end = std::min(p.size(), (chunk + 1) * chunk_size);
            for (std::size_t i = chunk * chunk_size; i < end; ++i) {
                if (!fluid.contains(p.material[i])) continue;  // another solver's particle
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
        }
    });
    return combine_checks(checks, p, materials);
}

}  // namespace matpoint
