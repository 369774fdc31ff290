#include "matpoint/geometry/shapes.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace matpoint {

template <int dim>
Vec<double, dim> Shape<dim>::bounds_min() const {
    if (type == ShapeType::box) return min;
    if (type == ShapeType::sphere) return Vec<double, dim>(center.array() - radius);
    if constexpr (dim == 3) return mesh->bounds_min();
    return min;
}

template <int dim>
Vec<double, dim> Shape<dim>::bounds_max() const {
    if (type == ShapeType::box) return max;
    if (type == ShapeType::sphere) return Vec<double, dim>(center.array() + radius);
    if constexpr (dim == 3) return mesh->bounds_max();
    return max;
}

template <int dim>
bool Shape<dim>::inside(const Vec<double, dim>& x) const {
    if (type == ShapeType::box) return (x.array() >= min.array()).all() && (x.array() <= max.array()).all();
    if (type == ShapeType::sphere) return (x - center).squaredNorm() <= radius * radius;
    if constexpr (dim == 3) return mesh->inside(x);
    return false;
}

template <int dim>
std::vector<char> Shape<dim>::inside(const std::vector<Vec<double, dim>>& xs) const {
    if constexpr (dim == 3)
        if (type == ShapeType::mesh) return mesh->inside(xs);
    std::vector<char> out(xs.size());
    for (std::size_t i = 0; i < xs.size(); ++i) out[i] = inside(xs[i]);
    return out;
}

template <int dim>
double Shape<dim>::volume() const {
    if (type == ShapeType::box) return (max - min).prod();
    if (type == ShapeType::sphere)
        return dim == 2 ? std::numbers::pi * radius * radius : 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
    return mesh->volume();
}

template <int dim>
double Shape<dim>::signed_distance(const Vec<double, dim>& x) const {
    if (type == ShapeType::sphere) return (x - center).norm() - radius;
    if (type == ShapeType::box) {
        // [Quilez]: outside part |max(q, 0)| plus the inside part min(max_a q_a, 0), q = |x - c| - h.
        const Vec<double, dim> c = 0.5 * (min + max), h = 0.5 * (max - min);
        const Vec<double, dim> q = (x - c).cwiseAbs() - h;
        return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    if constexpr (dim == 3) return mesh->signed_distance(x);
    return 0;
}

template struct Shape<2>;
template struct Shape<3>;

}  // namespace matpoint
