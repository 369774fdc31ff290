#pragma once
/// Rigid obstacles (colliders): a shape moved rigidly, x(t) = c(t) + R(t) (y - c0) with
/// c(t) = c0 + v t and R(t) the rotation by omega t about the shape's bounds centre c0.
///
/// Contact is decided by the signed distance phi of the shape (negative inside). Analytic shapes
/// evaluate it exactly; a mesh collider samples it once, at spacing dx, onto a grid around the
/// mesh (CGAL AABB-tree distances, sign from the inside test) and interpolates trilinearly.
/// The grid update enforces the contact condition on nodes with phi <= 0 (contact_velocity);
/// after advection, particles that ended inside are pushed back to the surface, and particles
/// whose step crossed a mesh's triangles (thin plates thinner than a cell, which no grid node
/// sees inside) are stopped on their side, so that nothing leaks through.
#include <cmath>
#include <memory>
#include <vector>

#include "matpoint/core/types.h"
#include "matpoint/geometry/shapes.h"
#include "matpoint/core/settings.h"

namespace matpoint {

/// Contact condition on a relative velocity v (v - v_collider) against a unit normal n pointing
/// out of the obstacle: sticky v = 0; slip v.n = 0; separate v.n = 0 only where v.n < 0.
/// Coulomb friction mu (slip, separate) while in contact: the tangential speed drops by mu |v.n|,
/// never reversing: v_t <- v_t max(0, 1 - mu |v.n| / |v_t|).
template <class T, int dim>
inline void contact_velocity(Vec<T, dim>& v, const Vec<T, dim>& n, BoundaryMode mode, T friction) {
    if (mode == BoundaryMode::sticky) {
        v.setZero();
        return;
    }
    const T vn = v.dot(n);
    if (mode == BoundaryMode::separate && vn >= T(0)) return;
    v -= vn * n;
    if (friction > T(0)) {
        const T vt = v.norm();
        if (vt > T(0)) v *= std::max(T(0), T(1) - friction * std::abs(vn) / vt);
    }
}

template <int dim>
class Collider {
public:
    /// dx: the simulation's grid spacing (the sampling of mesh distances).
    Collider(Shape<dim> shape, BoundaryMode mode, double friction, const Vec<double, dim>& velocity,
             const AngularVec<double, dim>& angular_velocity, double dx);

    BoundaryMode mode() const { return m_mode; }
    double friction() const { return m_friction; }
    bool is_mesh() const { return m_shape.type == ShapeType::mesh; }
    /// Whether the obstacle moves (and so can do work on the matter it touches).
    bool moving() const { return m_velocity.squaredNorm() > 0 || m_omega.squaredNorm() > 0; }

    /// Rotation R(t) and centre c(t).
    Mat<double, dim> rotation(double t) const;
    Vec<double, dim> centre(double t) const { return m_c0 + m_velocity * t; }
    /// Scene point x at time t in the shape's frame at t = 0.
    Vec<double, dim> to_local(const Vec<double, dim>& x, double t) const {
        return rotation(t).transpose() * (x - centre(t)) + m_c0;
    }
    /// Obstacle velocity at x: v + omega x (x - c(t)).
    Vec<double, dim> velocity_at(const Vec<double, dim>& x, double t) const;
    /// Signed distance at scene point x and time t; with normal != nullptr also the outward unit
    /// normal (the distance gradient) in scene coordinates.
    double phi(const Vec<double, dim>& x, double t, Vec<double, dim>* normal = nullptr) const;
    /// Whether the particle step x0 (time t0) -> x1 (time t1) crosses a mesh triangle; then n is
    /// the crossed face's normal in scene coordinates, turned to face x0's side.
    bool crosses(const Vec<double, dim>& x0, double t0, const Vec<double, dim>& x1, double t1,
                 Vec<double, dim>& n) const;
    /// A sphere around the obstacle at time t (centre, radius): nodes outside it cannot touch.
    double bounding_radius() const { return m_radius; }
    /// Spacing of the sampled distances (the grid's dx): their interpolation error is below it.
    double spacing() const { return m_h; }

private:
    double local_phi(const Vec<double, dim>& y, Vec<double, dim>* grad) const;

    Shape<dim> m_shape;
    BoundaryMode m_mode;
    double m_friction;
    Vec<double, dim> m_velocity;
    AngularVec<double, dim> m_omega;
    Vec<double, dim> m_c0;
    double m_radius = 0;
    double m_h = 0;  ///< distance-sample spacing and finite-difference step
    // Sampled signed distance for meshes (dense over the padded bounds, row-major x fastest).
    Vec<double, dim> m_sdf_origin = Vec<double, dim>::Zero();
    IVec<dim> m_sdf_n = IVec<dim>::Zero();
    std::vector<float> m_sdf;
};

}  // namespace matpoint
