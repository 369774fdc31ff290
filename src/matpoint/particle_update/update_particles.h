#pragma once
/// (4) Particle update: deformation, position, and the checks that stop a run before it turns
/// into NaN.
///   solids (uses_F): F <- (I + dt C) F, J = det F
///   fluids:          J <- (1 + dt tr C) J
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
#include "matpoint/particles/particle_set.h"
#include "matpoint/step/plan.h"

namespace matpoint {

/// First particle (in storage order) that failed a check, if any.
struct ParticleFailure {
    std::int64_t index = -1;  ///< storage index, -1: none
    std::string what;         ///< "J = -0.03" or "x is not finite"
};

/// Keeps a particle out of the colliders after its step x0 (time t) -> x (time t + dt): a step
/// that crossed a mesh's triangles is cut to its tangential part (or undone), a particle left
/// inside (phi < 0) is pushed back to the surface; either way its velocity relative to the
/// obstacle gets the contact condition.
template <class T, int dim>
inline void collide_particle(const std::vector<Collider<dim>>& colliders, double t, double dt, const Vec<T, dim>& x0,
                             Vec<T, dim>& x, Vec<T, dim>& v) {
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
        v = (rel + vc).template cast<T>();
        x = b.template cast<T>();
    }
}

/// Returns the failure of the lowest storage index (deterministic for any thread count) and the
/// largest particle speed [m/s] for the next time step.
template <class T, int dim>
ParticleFailure update_particles(ParticleSet<T, dim>& p, const std::vector<Material<T, dim>>& materials,
                                 const SparseGrid<T, dim>& grid, const Domain<T, dim>& domain,
                                 const std::vector<Collider<dim>>& colliders, double t, T dt, T& max_speed) {
    const auto& blocks = grid.particle_blocks();
    std::vector<std::int64_t> failed(blocks.size(), -1);
    std::vector<T> speed(blocks.size(), T(0));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size()), [&](const auto& range) {
        for (std::size_t pb = range.begin(); pb != range.end(); ++pb) {
            T vmax2 = T(0);
            for_each_material_run(p, materials, blocks[pb].begin, blocks[pb].end,
                                  [&](const auto& model, const Material<T, dim>&, std::uint32_t i0, std::uint32_t i1) {
                using Model = std::decay_t<decltype(model)>;
                if constexpr (is_projection_model<Model>()) return;  // advected on the MAC grid
                for (std::uint32_t i = i0; i < i1; ++i) {
                    if constexpr (Model::uses_F) {
                        Mat<T, dim> A = dt * p.C[i];
                        A.diagonal().array() += T(1);
                        p.F[i] = A * p.F[i];
                        p.J[i] = p.F[i].determinant();
                    } else {
                        p.J[i] *= T(1) + dt * p.C[i].trace();
                    }
                    const T v2 = p.v[i].squaredNorm();
                    bool ok = std::isfinite(v2) && std::isfinite(p.J[i]);
                    if constexpr (Model::requires_positive_J) ok = ok && p.J[i] > T(0);
                    if (!ok && failed[pb] < 0) failed[pb] = i;
                    vmax2 = std::max(vmax2, v2);
                    const Vec<T, dim> x0 = p.x[i];
                    p.x[i] += dt * p.v[i];
                    if (!colliders.empty()) collide_particle(colliders, t, double(dt), x0, p.x[i], p.v[i]);
                    p.x[i] = p.x[i].cwiseMax(domain.min).cwiseMin(domain.max);
                }
            });
            speed[pb] = vmax2;
        }
    });
    T vmax2 = T(0);
    for (T s : speed) vmax2 = std::max(vmax2, s);
    max_speed = std::sqrt(vmax2);

    ParticleFailure f;
    for (std::int64_t k : failed)
        if (k >= 0) {
            f.index = k;
            break;
        }
    if (f.index >= 0) {
        const std::size_t i = std::size_t(f.index);
        const double v2 = double(p.v[i].squaredNorm());
        if (!std::isfinite(v2))
            f.what = "|v| = " + format_number(std::sqrt(v2));
        else
            f.what = "J = " + format_number(double(p.J[i]));
    }
    return f;
}

}  // namespace matpoint
