#pragma once
/// Analytic shapes for bodies (and, later, colliders), and sampling them into particle positions.
#include <cstdint>
#include <vector>

#include "matpoint/core/types.h"

namespace matpoint {

enum class ShapeType { box, sphere };

/// A box [min, max], or a sphere (a disk in 2D) of centre and radius. Lengths in m.
template <int dim>
struct Shape {
    ShapeType type = ShapeType::box;
    Vec<double, dim> min = Vec<double, dim>::Zero(), max = Vec<double, dim>::Ones();
    Vec<double, dim> center = Vec<double, dim>::Zero();
    double radius = 0;

    Vec<double, dim> bounds_min() const;
    Vec<double, dim> bounds_max() const;
    bool inside(const Vec<double, dim>& x) const;
    /// Exact volume [m^dim]: prod(max - min); pi r^2 (2D) or 4/3 pi r^3 (3D).
    double volume() const;
};

/// Regular lattice sampling: about particles_per_cell points per grid cell of size dx, on a
/// lattice fitted to the bounding box (per axis n = round(L / s) points, s = dx ppc^(-1/dim),
/// at cell centres), keeping the points inside the shape.
template <int dim>
std::vector<Vec<double, dim>> sample_lattice(const Shape<dim>& shape, double dx, double particles_per_cell);

}  // namespace matpoint
