#pragma once
// Small helpers shared by the tests: building simulations in code, random matrices.
#include <random>

#include "matpoint/geometry/shapes.h"
#include "matpoint/step/simulation.h"

namespace matpoint::test {

template <int dim>
Vec<double, dim> uniform_vec(double v) {
    return Vec<double, dim>::Constant(v);
}

/// Random matrix near the identity: I + s U(-1, 1) entries.
template <int dim>
Mat<double, dim> random_deformation(std::mt19937& rng, double s) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Mat<double, dim> F = Mat<double, dim>::Identity();
    for (int i = 0; i < dim; ++i)
        for (int j = 0; j < dim; ++j) F(i, j) += s * u(rng);
    return F;
}

/// Random proper rotation.
template <int dim>
Mat<double, dim> random_rotation(std::mt19937& rng) {
    std::normal_distribution<double> n(0.0, 1.0);
    Mat<double, dim> A;
    for (int i = 0; i < dim; ++i)
        for (int j = 0; j < dim; ++j) A(i, j) = n(rng);
    Eigen::HouseholderQR<Mat<double, dim>> qr(A);
    Mat<double, dim> Q = qr.householderQ();
    if (Q.determinant() < 0) Q.col(0) *= -1.0;
    return Q;
}

/// A simulation of the box [lo, hi] (default the unit box) with walls of the given mode.
template <int dim>
Simulation<double, dim> box_simulation(double dx, const Vec<double, dim>& gravity, const SolverSettings& s = {},
                                       BoundaryMode mode = BoundaryMode::slip,
                                       const Vec<double, dim>& lo = Vec<double, dim>::Zero(),
                                       const Vec<double, dim>& hi = Vec<double, dim>::Ones()) {
    Domain<double, dim> d;
    d.min = lo, d.max = hi, d.boundary.fill(mode);
    return Simulation<double, dim>(d, dx, gravity, s);
}

/// Fills a shape with lattice particles of one material into sim (as the scene loader does).
template <int dim>
int add_body(Simulation<double, dim>& sim, const std::string& name, int material, const Shape<dim>& shape,
             double ppc, const Vec<double, dim>& velocity) {
    const auto xs = sample_shape(shape, sim.dx(), ppc);
    const double Vp = shape.volume() / double(xs.size());
    const double rho = sim.materials()[std::size_t(material)].density;
    const int body = sim.add_body(name, material);
    for (const auto& x : xs) sim.particles().push_back(x, velocity, rho * Vp, 1.0, material, body);
    sim.refresh_max_speed();
    return body;
}

template <int dim>
Shape<dim> box(const Vec<double, dim>& lo, const Vec<double, dim>& hi) {
    Shape<dim> s;
    s.type = ShapeType::box;
    s.min = lo;
    s.max = hi;
    return s;
}

template <int dim>
Shape<dim> sphere(const Vec<double, dim>& c, double r) {
    Shape<dim> s;
    s.type = ShapeType::sphere;
    s.center = c;
    s.radius = r;
    return s;
}

/// A soft Neo-Hookean solid (E = 0.1 MPa), the tests' default body.
inline constexpr const char* jelly =
    R"({"model": "neo_hookean", "density": 1000, "youngs_modulus": 1e5, "poisson_ratio": 0.3})";

/// A material from inline JSON text, e.g. R"({"model": "neo_hookean", ...})".
template <int dim>
Material<double, dim> material_from(const std::string& json_text, const std::string& name = "m") {
    const nlohmann::json j = nlohmann::json::parse(json_text);
    JsonReader r(j, "test");
    return read_material<double, dim>(r, name);
}

}  // namespace matpoint::test
