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

#include "matpoint/colliders/collider.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/p2g/particles_to_mac.h"
#include "matpoint/particle_update/update_particles.h"
#include "matpoint/particles/particle_set.h"
#include "matpoint/step/plan.h"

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

/// Moves the particles by dt through the face field u (mac.u, plus the volume correction where
/// one runs); fluid: per material, whether it is advected here (empty: all). Returns the storage index of the first particle with a non-finite
/// position or velocity (-1: none) and sets max_speed [m/s] from the particle velocities.
template <class T, int dim, class Faces>
std::int64_t advect_particles(ParticleSet<T, dim>& p, const MacGrid<T, dim>& mac, const Faces& u, const Domain<T, dim>& domain,
                              const std::vector<Collider<dim>>& colliders, Advection scheme, double t, T dt, T& max_speed,
                              const std::vector<char>& fluid = {}) {
    // Keep particles a hair inside the walls so that they stay in the domain's cells.
    const T inset = T(1e-4) * mac.dx();
    const Vec<T, dim> lo = domain.min + Vec<T, dim>::Constant(inset), hi = domain.max - Vec<T, dim>::Constant(inset);
    auto clamp = [&](const Vec<T, dim>& x) { return Vec<T, dim>(x.cwiseMax(lo).cwiseMin(hi)); };
    auto vel = [&](const Vec<T, dim>& x) { return mac_velocity(mac, u, clamp(x)); };
    std::vector<std::int64_t> failed(p.size() > 0 ? (p.size() + 1023) / 1024 : 0, -1);
    std::vector<T> speed(failed.size(), T(0));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, failed.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t chunk = r.begin(); chunk != r.end(); ++chunk) {
            T vmax2 = T(0);
            const std::size_t end = std::min(p.size(), (chunk + 1) * 1024);
            for (std::size_t i = chunk * 1024; i < end; ++i) {
                if (!fluid.empty() && !fluid[std::size_t(p.material[i])]) continue;  // an MPM body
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
                const T v2 = p.v[i].squaredNorm();
                if (!(std::isfinite(v2) && x.allFinite())) {
                    if (failed[chunk] < 0) failed[chunk] = std::int64_t(i);
                    continue;
                }
                if (!colliders.empty()) collide_particle(colliders, t, double(dt), x0, x, p.v[i]);
                p.x[i] = clamp(x);
                vmax2 = std::max(vmax2, v2);
            }
            speed[chunk] = vmax2;
        }
    });
    T vmax2 = T(0);
    for (T s : speed) vmax2 = std::max(vmax2, s);
    max_speed = std::sqrt(vmax2);
    for (std::int64_t k : failed)
        if (k >= 0) return k;
    return -1;
}

}  // namespace matpoint
