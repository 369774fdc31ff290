#include "matpoint/geometry/shapes.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace matpoint {

template <int dim>
Vec<double, dim> Shape<dim>::bounds_min() const {
    return type == ShapeType::box ? min : Vec<double, dim>(center.array() - radius);
}

template <int dim>
Vec<double, dim> Shape<dim>::bounds_max() const {
    return type == ShapeType::box ? max : Vec<double, dim>(center.array() + radius);
}

template <int dim>
bool Shape<dim>::inside(const Vec<double, dim>& x) const {
    if (type == ShapeType::box) return (x.array() >= min.array()).all() && (x.array() <= max.array()).all();
    return (x - center).squaredNorm() <= radius * radius;
}

template <int dim>
double Shape<dim>::volume() const {
    if (type == ShapeType::box) return (max - min).prod();
    return dim == 2 ? std::numbers::pi * radius * radius : 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
}

template <int dim>
std::vector<Vec<double, dim>> sample_lattice(const Shape<dim>& shape, double dx, double particles_per_cell) {
    const double s = dx * std::pow(particles_per_cell, -1.0 / dim);
    const Vec<double, dim> lo = shape.bounds_min(), hi = shape.bounds_max();
    IVec<dim> n;
    Vec<double, dim> step;
    for (int a = 0; a < dim; ++a) {
        n[a] = std::max(1, int(std::lround((hi[a] - lo[a]) / s)));
        step[a] = (hi[a] - lo[a]) / n[a];
    }
    std::vector<Vec<double, dim>> out;
    IVec<dim> i = IVec<dim>::Zero();
    while (true) {
        const Vec<double, dim> x = lo + ((i.template cast<double>().array() + 0.5) * step.array()).matrix();
        if (shape.inside(x)) out.push_back(x);
        int a = 0;
        while (a < dim && ++i[a] == n[a]) i[a++] = 0;
        if (a == dim) break;
    }
    return out;
}

template struct Shape<2>;
template struct Shape<3>;
template std::vector<Vec<double, 2>> sample_lattice(const Shape<2>&, double, double);
template std::vector<Vec<double, 3>> sample_lattice(const Shape<3>&, double, double);

}  // namespace matpoint
