// build: a SceneSpec (scene_spec.h) -> a started Simulation: the bodies sampled into particles,
// the colliders added.
#include <algorithm>
#include <cmath>
#include <memory>
#include <variant>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/scene/scene_spec.h"

namespace matpoint {

namespace {

/// The samples of a projection liquid outside every MPM body and every collider (as placed at
/// t = 0): the liquid makes room for what is placed in it (a block floating in a tank is written
/// as a tank full of water and a block; a tank with a curved wall as a full box and a collider).
template <class T, int dim>
std::vector<Vec<double, dim>> outside_bodies_and_colliders(const SceneSpec<T, dim>& spec, std::vector<Vec<double, dim>> xs) {
    auto drop_inside = [&xs](const Shape<dim>& shape) {
        const std::vector<char> in = shape.inside(xs);
        std::size_t k = 0;
        for (std::size_t i = 0; i < xs.size(); ++i)
            if (!in[i]) xs[k++] = xs[i];
        xs.resize(k);
    };
    for (const ColliderSpec<dim>& c : spec.colliders) drop_inside(c.shape);
    for (const BodySpec<dim>& other : spec.bodies)
        if (!spec.materials[std::size_t(other.material)].projection()) drop_inside(other.shape);
    return xs;
}

/// Samples body b into particles: volumes exact (V_p = shape volume / N, so body mass = density x
/// volume), velocities v + omega x (x - centre), J from the hydrostatic start where asked. A
/// projection liquid's samples inside MPM bodies and colliders are dropped (after V_p is set).
template <class T, int dim>
void add_particles(const SceneSpec<T, dim>& spec, const BodySpec<dim>& body, Simulation<T, dim>& sim) {
    const std::string& file = spec.info.file;
    std::vector<Vec<double, dim>> xs =
        sample_shape(body.shape, spec.dx, body.particles_per_cell, body.sampling, std::uint64_t(body.seed));
    if (xs.empty())
        throw InputError(file + ": " + body.shape_pointer + ": body \"" + body.name +
                         "\" has no particles (shape too small for dx and particles_per_cell)");
    // (A winding-number solid whose holes could not be filled has no closed volume: then the
    // sampling density's estimate, N dx^dim / ppc.)
    double volume = body.shape.volume();
    if (!(volume > 0)) volume = double(xs.size()) * std::pow(spec.dx, dim) / body.particles_per_cell;
    const double Vp = volume / double(xs.size());
    const Material<T, dim>& material = sim.materials()[std::size_t(body.material)];
    if (material.projection()) xs = outside_bodies_and_colliders(spec, std::move(xs));
    Vec<double, dim> centre = Vec<double, dim>::Zero();
    for (const auto& x : xs) centre += x;
    centre /= double(xs.size());
    // Hydrostatic start: J = 1 - rho g depth / kappa, depth below the body's top along gravity.
    double kappa = 0, top = 0;
    Vec<double, dim> up = Vec<double, dim>::Zero();
    if (body.hydrostatic && !material.projection()) {  // incompressible: J = 1 at any depth
        kappa = double(std::get<VolumetricFluid<T, dim>>(material.model).kappa);
        if (spec.gravity.norm() > 0) up = -spec.gravity / spec.gravity.norm();
        top = -1e300;
        for (int c = 0; c < (1 << dim); ++c) {  // highest point of the shape along up
            Vec<double, dim> corner;
            for (int a = 0; a < dim; ++a) corner[a] = (c >> a) & 1 ? body.shape.bounds_max()[a] : body.shape.bounds_min()[a];
            top = std::max(top, body.shape.type == ShapeType::box ? up.dot(corner) : up.dot(body.shape.center) + body.shape.radius);
        }
    }
    const int index = sim.add_body(body.name, body.material, body.slip, body.fixed);
    sim.particles().reserve(sim.particles().size() + xs.size());  // exact: no doubling growth
    for (const auto& x : xs) {
        Vec<double, dim> v = body.velocity;
        const Vec<double, dim> r = x - centre;
        if constexpr (dim == 2)
            v += body.angular_velocity[0] * Vec<double, 2>(-r[1], r[0]);
        else
            v += body.angular_velocity.cross(r);
        double J = 1;
        if (kappa > 0) {
            J = 1 - double(material.density) * spec.gravity.norm() * (top - up.dot(x)) / kappa;
            if (J <= 0.5)
                throw InputError(file + ": " + body.initial_pointer + ": body \"" + body.name + "\": hydrostatic compression J = " +
                                 format_number(J) + " is too large for bulk_modulus " + format_number(kappa));
        }
        const double V0 = Vp / J;  // reference volume at J = 1
        sim.particles().push_back(x.template cast<T>(), v.template cast<T>(), T(double(material.density) * V0), T(J),
                                  body.material, index);
    }
}

}  // namespace

template <class T, int dim>
LoadedScene<dim, T> build(const SceneSpec<T, dim>& spec) {
    LoadedScene<dim, T> out;
    out.info = spec.info;
    out.info.resolved = spec.resolved;
    Domain<T, dim> domain;
    domain.min = spec.domain.min.template cast<T>();
    domain.max = spec.domain.max.template cast<T>();
    domain.boundary = spec.domain.boundary;
    for (int f = 0; f < 2 * dim; ++f) domain.friction[f] = T(spec.domain.friction[f]);
    out.sim = std::make_unique<Simulation<T, dim>>(domain, T(spec.dx), spec.gravity.template cast<T>(), spec.solver);
    Simulation<T, dim>& sim = *out.sim;
    for (const Material<T, dim>& m : spec.materials) sim.add_material(m);
    for (const BodySpec<dim>& body : spec.bodies) add_particles(spec, body, sim);
    for (const ColliderSpec<dim>& c : spec.colliders)
        sim.add_collider(Collider<dim>(c.shape, c.mode, c.friction, c.velocity, c.angular_velocity, spec.dx));
    sim.refresh_max_speed();
    sim.start();
    return out;
}

template LoadedScene<2, double> build(const SceneSpec<double, 2>&);
template LoadedScene<3, double> build(const SceneSpec<double, 3>&);
template LoadedScene<2, float> build(const SceneSpec<float, 2>&);
template LoadedScene<3, float> build(const SceneSpec<float, 3>&);

}  // namespace matpoint
