#pragma once
/// (4) Particle update: deformation, position, and the checks that stop a run before it turns
/// into NaN.
///   solids (uses_F): F <- (I + dt C) F, J = det F
///   fluids:          J <- (1 + dt tr C) J    (tr C = div_v where only that is stored)
///   all:             x <- x + dt v, clamped into the domain [min, max]
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/colliders/collider.h"
#include "matpoint/core/format.h"
#include "matpoint/grid/sparse_grid.h"
#include "matpoint/materials/material.h"
#include "matpoint/p2g/particles_to_grid.h"
#include "matpoint/particle_update/particle_checks.h"
#include "matpoint/particles/particle_set.h"
#include "matpoint/step/plan.h"

namespace matpoint {

/// Keeps a particle out of the colliders after its step x0 (time t) -> x (time t + dt): a step
/// that crossed a mesh's triangles is cut to its tangential part (or undone), a particle left
/// inside (phi < 0) is pushed back to the surface; either way its velocity relative to the
/// obstacle gets the contact condition. Returns the work per unit mass the colliders did,
/// sum (v_after - v_before).v_collider [J/kg] (zero for obstacles at rest).
template <class T, int dim>
inline double collide_particle(const std::vector<Collider<dim>>& colliders, double t, double dt, const Vec<T, dim>& x0,
                               Vec<T, dim>& x, Vec<T, dim>& v) {
    double work = 0;
    for (const Collider<dim>& c : colliders) {
        const Vec<double, dim> a = x0.template cast<double>();
        Vec<double, dim> b = x.template cast<double>();
        // Cheap rejections first: outside the bounding sphere nothing can touch; the triangle
        // query only runs where the sampled distance says the step may reach the surface.
        const double reach = (b - a).norm() + c.spacing();
        if ((a - c.centre(t)).norm() > c.bounding_radius() + reach) continue;
        Vec<double, dim> n;
        bool contact = false;
        if (c.is_mesh() && std::abs(c.phi(a, t)) <= reach && c.crosses(a, t, b, t + dt, n)) {
            b -= (b - a).dot(n) * n;  // keep the tangential part of the move
            if (c.crosses(a, t, b, t + dt, n)) b = a;
            contact = true;
        }
        Vec<double, dim> n_phi;
        const double phi = c.phi(b, t + dt, &n_phi);
        if (phi < 0 && n_phi.squaredNorm() > 0) {
            b -= phi * n_phi;
            n = n_phi;
            contact = true;
        }
        if (!contact) continue;
        const Vec<double, dim> vc = c.velocity_at(b, t + dt);
        Vec<double, dim> rel = v.template cast<double>() - vc;
        if (n.squaredNorm() > 0) contact_velocity<double, dim>(rel, n, c.mode(), c.friction());
        const Vec<T, dim> v_new = (rel + vc).template cast<T>();
        work += (v_new - v).template cast<double>().dot(vc);
        v = v_new;
        x = b.template cast<T>();
    }
    return work;
}

/// Updates F (or J) and x of every MPM particle and checks the new state (particle_checks.h).
template <class T, int dim>
ParticleCheck update_particles(ParticleSet<T, dim>& p, const std::vector<Material<T, dim>>& materials,
                               const SparseGrid<T, dim>& grid, const StepPlan<T, dim>& plan,
                               const std::vector<Collider<dim>>& colliders, double t, T dt) {
    const auto& blocks = grid.particle_blocks();
    const Domain<T, dim>& domain = plan.domain;
    const T dx = grid.dx();
    std::vector<ChunkCheck<T, dim>> checks(blocks.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size()), [&](const auto& range) {
        for (std::size_t pb = range.begin(); pb != range.end(); ++pb) {
            ChunkCheck<T, dim>& check = checks[pb];
            for_each_material_run(p, materials, blocks[pb].begin, blocks[pb].end,
                                  [&](const auto& model, const Material<T, dim>& mat, std::uint32_t i0, std::uint32_t i1) {
                using Model = std::decay_t<decltype(model)>;
                if constexpr (is_projection_model<Model>()) return;  // advected on the MAC grid
                RunSums<T, dim> sums;
                for (std::uint32_t i = i0; i < i1; ++i) {
                    if constexpr (Model::uses_F) {
                        Mat<T, dim> A = dt * p.C[i];
                        A.diagonal().array() += T(1);
                        p.F[i] = A * p.F[i];
                        p.J[i] = p.F[i].determinant();
                    } else {
                        p.J[i] *= T(1) + dt * p.divergence(i);
                    }
                    if (!std::isfinite(p.v[i].squaredNorm())) check.fail(i, ParticleFault::velocity);
                    else if (!J_in_bounds<Model>(mat, p.J[i])) check.fail(i, ParticleFault::J);
                    const Vec<T, dim> x0 = p.x[i];
                    Vec<T, dim> x = x0 + dt * p.v[i];
                    if (!colliders.empty())
                        check.collider_work += double(p.m[i]) * collide_particle(colliders, t, double(dt), x0, x, p.v[i]);
                    p.x[i] = x.cwiseMax(domain.min).cwiseMin(domain.max);
                    if (beyond_domain(x, p.x[i], dx))
                        check.fail(i, ParticleFault::domain, double((x - p.x[i]).cwiseAbs().maxCoeff() / dx));
                    sums.add(p.m[i], p.x[i], p.v[i], plan.gravity);
                }
                sums.into(check);
            });
        }
    });
    return combine_checks(checks, p, materials);
}

}  // namespace matpoint
