#pragma once
/// (4) The checks a particle update makes on the state it produced, folded into its own pass so
/// that they cost a few flops per particle:
///   - v and x finite, J inside the material's bounds (J_min, J_max) (J <= 0 always fails for
///     models that require J > 0);
///   - (MPM) no particle steps more than one cell beyond the domain: the walls stop the grid
///     velocity, so a particle that does moves past the step's CFL limit;
///   - the sums the energy check needs: E = sum 1/2 m |v|^2 - sum m g.x [J] and the work done by
///     moving colliders on the particles, sum m (v_after - v_before).v_collider [J].
/// The pass is split into chunks (the grid's particle blocks, or fixed runs); each chunk keeps its
/// first failure and its partial sums, and the chunks are combined in order: the result is the
/// same for any thread count.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "matpoint/core/format.h"
#include "matpoint/materials/material.h"
#include "matpoint/particles/particle_check.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

enum class ParticleFault : std::uint8_t { none, velocity, position, J, domain };

/// One chunk's share of the checks.
template <class T, int dim>
struct ChunkCheck {
    std::int64_t failed = -1;  ///< storage index of the chunk's first failed particle
    ParticleFault fault = ParticleFault::none;
    double value = 0;          ///< the offending value (cells beyond the domain)
    double kinetic = 0, potential = 0, collider_work = 0;
    T vmax2 = T(0);

    void fail(std::size_t i, ParticleFault f, double v = 0) {
        if (failed >= 0) return;
        failed = std::int64_t(i), fault = f, value = v;
    }
};

/// Energy sums of a run of particles in T (short runs: a block's worth), added to a chunk in
/// double once per run.
template <class T, int dim>
struct RunSums {
    T mv2 = T(0), mgx = T(0), vmax2 = T(0);
    void add(T m, const Vec<T, dim>& x, const Vec<T, dim>& v, const Vec<T, dim>& gravity) {
        const T v2 = v.squaredNorm();
        mv2 += m * v2;
        mgx += m * gravity.dot(x);
        vmax2 = std::max(vmax2, v2);
    }
    void into(ChunkCheck<T, dim>& c) const {
        c.kinetic += 0.5 * double(mv2);
        c.potential -= double(mgx);
        c.vmax2 = std::max(c.vmax2, vmax2);
    }
};

/// Whether J lies inside the material's bounds (and J > 0 where the model requires it).
template <class Model, class T, int dim>
inline bool J_in_bounds(const Material<T, dim>& m, T J) {
    if constexpr (Model::requires_positive_J)
        if (!(J > T(0))) return false;
    return J > m.J_min && J < m.J_max;
}

/// Whether x, before clamping into the domain, lay more than `reach` [m] outside it.
template <class T, int dim>
inline bool beyond_domain(const Vec<T, dim>& x, const Vec<T, dim>& clamped, T reach) {
    return (x - clamped).cwiseAbs().maxCoeff() > reach;
}

template <class T, int dim>
ParticleCheck combine_checks(const std::vector<ChunkCheck<T, dim>>& chunks, const ParticleSet<T, dim>& p,
                             const std::vector<Material<T, dim>>& materials) {
    ParticleCheck c;
    T vmax2 = T(0);
    const ChunkCheck<T, dim>* first = nullptr;
    for (const ChunkCheck<T, dim>& k : chunks) {
        c.kinetic += k.kinetic;
        c.potential += k.potential;
        c.collider_work += k.collider_work;
        vmax2 = std::max(vmax2, k.vmax2);
        if (k.failed >= 0 && (!first || k.failed < first->failed)) first = &k;  // the lowest index: any chunk order
    }
    c.max_speed = std::sqrt(double(vmax2));
    if (!first) return c;
    c.failed = first->failed;
    const std::size_t i = std::size_t(first->failed);
    switch (first->fault) {
        case ParticleFault::velocity: c.what = "|v| = " + format_number(double(p.v[i].norm())); break;
        case ParticleFault::position: c.what = "x is not finite"; break;
        case ParticleFault::J: {
            const Material<T, dim>& m = materials[std::size_t(p.material[i])];
            const double lo = m.requires_positive_J() ? std::max(0.0, double(m.J_min)) : double(m.J_min);
            c.what = "J = " + format_number(double(p.J[i])) + ", outside material \"" + m.name + "\"'s bounds (" +
                     format_number(lo) + ", " + format_number(double(m.J_max)) + ")";
            break;
        }
        case ParticleFault::domain:
            c.what = "left the domain by " + format_number(first->value) + " cells in one step (|v| = " +
                     format_number(double(p.v[i].norm())) + " m/s)";
            break;
        case ParticleFault::none: break;
    }
    return c;
}

}  // namespace matpoint
