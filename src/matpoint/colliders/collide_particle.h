#pragma once
/// The particle side of collider contact, shared by the MPM particle update and the projection
/// fluid's advection (the grid side is in grid_update/grid_update.h).
#include <cmath>
#include <vector>

#include "matpoint/colliders/collider.h"
#include "matpoint/core/types.h"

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

}  // namespace matpoint
