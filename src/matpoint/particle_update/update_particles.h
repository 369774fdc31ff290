#pragma once
/// (4) Particle update: deformation, position, and the checks that stop a run before it turns
/// into NaN.
///   solids (uses_F): F <- (I + dt C) F, then the plastic models' return mapping F -> F_e
///                    (materials/plasticity.h), J = det F
///   fluids:          J <- (1 + dt tr C) J    (tr C = div_v where only that is stored)
///   all:             x <- x + dt v, clamped into the domain [min, max]
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/colliders/collide_particle.h"
#include "matpoint/colliders/collider.h"
#include "matpoint/core/lanes.h"
#include "matpoint/core/settings.h"
#include "matpoint/grid/sparse_grid.h"
#include "matpoint/materials/material.h"
#include "matpoint/particle_update/particle_checks.h"
#include "matpoint/particles/material_runs.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// (I + dt C) F, entry by entry in scalars; C: anything with C(r, k) (an Eigen matrix, or G2P's
/// GradientPacks in the fused pass, read from registers). dt C is rounded before the 1 is added
/// (core/lanes.h rounded): whether the compiler fused the two into one multiply-add depended on
/// where C came from, and the fused pass and the separate stage must give the same bits.
template <class T, int dim, class Gradient>
[[gnu::always_inline]] inline Mat<T, dim> advanced_F(const Mat<T, dim>& F, const Gradient& C, T dt) {
    T a[dim][dim];
    for (int r = 0; r < dim; ++r)
        for (int k = 0; k < dim; ++k) a[r][k] = rounded(dt * C(r, k)) + (r == k ? T(1) : T(0));
    Mat<T, dim> Fn;
    for (int j = 0; j < dim; ++j)
        for (int r = 0; r < dim; ++r) {
            T sum = a[r][0] * F(0, j);
            for (int k = 1; k < dim; ++k) sum += a[r][k] * F(k, j);
            Fn(r, j) = sum;
        }
    return Fn;
}

/// The particle update of one step, a particle at a time, for the separate stage below and for
/// the pass that fuses it into G2P (solvers/mpm_solver.h): each particle block keeps its checks
/// (one chunk), and each material run of a block its energy sums, so that both orders give the
/// same bits.
template <class T, int dim>
class ParticleUpdater {
public:
    ParticleUpdater(ParticleSet<T, dim>& p, const std::vector<Material<T, dim>>& materials, const SparseGrid<T, dim>& grid,
                    const StepPlan<T, dim>& plan, const std::vector<Collider<dim>>& colliders, double t, T dt)
        : m_p(p), m_materials(materials), m_plan(plan), m_colliders(colliders), m_t(t), m_dt(dt), m_dx(grid.dx()),
          m_checks(grid.particle_blocks().size()) {}

    /// The update of the particles of one material run of particle block pb: call it for each
    /// particle in storage order, then finish().
    template <class Model>
    class Run {
    public:
        Run(ParticleUpdater& u, ChunkCheck<T, dim>& check, const Model& model, const Material<T, dim>& mat)
            : m_u(u), m_check(check), m_model(model), m_mat(mat) {}
        /// Particle i, with its velocity gradient C (anything with C(r, k)).
        template <class Gradient>
        [[gnu::always_inline]] void operator()(std::uint32_t i, const Gradient& C) {
            ParticleSet<T, dim>& p = m_u.m_p;
            const T dt = m_u.m_dt;
            if constexpr (Model::uses_F) {
                p.F[i] = advanced_F(p.F[i], C, dt);
                if constexpr (PlasticModel<Model>) {  // the return mapping: F -> F_e (plasticity.h)
                    T none = T(0);
                    T& state = keeps_plastic_state<Model>() ? p.plastic[i] : none;
                    if constexpr (keeps_stress<Model>())
                        m_model.project_plastic(p.F[i], state, dt, &p.tau[i]);  // and tau for the next P2G
                    else
                        m_model.project_plastic(p.F[i], state, dt);
                }
                p.J[i] = p.F[i].determinant();
            } else {
                p.J[i] *= T(1) + rounded(dt * p.divergence(i));
            }
            // v was just written by G2P in the fused pass: read it entry by entry (as vectors, the
            // reads would wait on store forwarding), and keep x and v in locals. dt v is rounded
            // before it is added (as dt C in advanced_F): the compiler fused the two in one of the
            // two passes and not in the other.
            Vec<T, dim> v, x0, x;
            for (int a = 0; a < dim; ++a) {
                v[a] = p.v[i][a];
                x0[a] = p.x[i][a];
                x[a] = x0[a] + rounded(dt * v[a]);
            }
            if (!std::isfinite(v.squaredNorm())) m_check.fail(i, ParticleFault::velocity);
            else if (!J_in_bounds<Model>(m_mat, p.J[i])) m_check.fail(i, ParticleFault::J);
            if (!m_u.m_colliders.empty()) {
                m_check.collider_work += double(p.m[i]) * collide_particle(m_u.m_colliders, m_u.m_t, double(dt), x0, x, v);
                p.v[i] = v;
            }
            const Domain<T, dim>& domain = m_u.m_plan.domain;
            const Vec<T, dim> clamped = x.cwiseMax(domain.min).cwiseMin(domain.max);
            p.x[i] = clamped;
            if (beyond_domain(x, clamped, m_u.m_dx))
                m_check.fail(i, ParticleFault::domain, double((x - clamped).cwiseAbs().maxCoeff() / m_u.m_dx));
            m_sums.add(p.m[i], clamped, v, m_u.m_plan.gravity);
        }
        void finish() { m_sums.into(m_check); }

    private:
        ParticleUpdater& m_u;
        ChunkCheck<T, dim>& m_check;
        const Model& m_model;
        const Material<T, dim>& m_mat;
        RunSums<T, dim> m_sums;
    };

    template <class Model>
    Run<Model> run(std::size_t pb, const Model& model, const Material<T, dim>& mat) {
        return Run<Model>(*this, m_checks[pb], model, mat);
    }
    /// The checks of the whole pass (particle_checks.h).
    ParticleCheck result() const { return combine_checks(m_checks, m_p, m_materials); }

private:
    ParticleSet<T, dim>& m_p;
    const std::vector<Material<T, dim>>& m_materials;
    const StepPlan<T, dim>& m_plan;
    const std::vector<Collider<dim>>& m_colliders;
    double m_t;
    T m_dt, m_dx;
    std::vector<ChunkCheck<T, dim>> m_checks;
};

/// Updates F (or J) and x of the particles of the materials in `mpm` and checks the new state
/// (particle_checks.h).
template <class T, int dim>
ParticleCheck update_particles(ParticleSet<T, dim>& p, const std::vector<Material<T, dim>>& materials,
                               const MaterialMask& mpm, const SparseGrid<T, dim>& grid, const StepPlan<T, dim>& plan,
                               const std::vector<Collider<dim>>& colliders, double t, T dt) {
    const auto& blocks = grid.particle_blocks();
    ParticleUpdater<T, dim> updater(p, materials, grid, plan, colliders, t, dt);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size()), [&](const auto& range) {
        for (std::size_t pb = range.begin(); pb != range.end(); ++pb)
            for_each_material_run(p, materials, mpm, blocks[pb].begin, blocks[pb].end,
                                  [&](const auto& model, const Material<T, dim>& mat, std::uint32_t i0, std::uint32_t i1) {
                auto run = updater.run(pb, model, mat);
                for (std::uint32_t i = i0; i < i1; ++i) {
                    if constexpr (std::decay_t<decltype(model)>::uses_F)
                        run(i, p.affine(i));
                    else
                        run(i, Mat<T, dim>::Zero());  // not read: J's update takes tr C from the particle
                }
                run.finish();
            });
    });
    return updater.result();
}

}  // namespace matpoint
