#pragma once
/// Shapes for bodies and colliders (box, sphere, triangle mesh), and sampling them into particles.
#include <cstdint>
#include <memory>
#include <vector>

#include "matpoint/core/types.h"
#include "matpoint/geometry/mesh.h"

namespace matpoint {

enum class ShapeType { box, sphere, mesh };

/// A box [min, max]; a sphere (a disk in 2D) of centre and radius; or (3D) the solid bounded by a
/// triangle mesh, already scaled, rotated and translated into scene coordinates. Lengths in m.
template <int dim>
struct Shape {
    ShapeType type = ShapeType::box;
    Vec<double, dim> min = Vec<double, dim>::Zero(), max = Vec<double, dim>::Ones();
    Vec<double, dim> center = Vec<double, dim>::Zero();
    double radius = 0;
    std::shared_ptr<const MeshSolid> mesh;  ///< ShapeType::mesh (dim == 3 only)

    Vec<double, dim> bounds_min() const;
    Vec<double, dim> bounds_max() const;
    /// Centre of the bounds (the pivot of a collider's rotation).
    Vec<double, dim> bounds_center() const { return 0.5 * (bounds_min() + bounds_max()); }
    bool inside(const Vec<double, dim>& x) const;
    std::vector<char> inside(const std::vector<Vec<double, dim>>& xs) const;
    /// Exact volume [m^dim]: prod(max - min); pi r^2 (2D) or 4/3 pi r^3 (3D); CGAL's for meshes.
    double volume() const;
    /// Signed distance [m], negative inside (unsigned for open meshes).
    double signed_distance(const Vec<double, dim>& x) const;
};

enum class Sampling { grid, jittered, poisson };

/// Particle positions inside shape at about particles_per_cell per grid cell of size dx:
/// grid: a lattice of spacing s = dx ppc^(-1/dim) fitted to the bounds (n = round(L / s) points per
///       axis at cell centres);
/// jittered: the same lattice, each point moved uniformly within its lattice cell;
/// poisson: Poisson-disk blue noise [Bridson 2007] with radius r set for the same density
///       (this sampler reaches about 0.62 / r^2 points per m^2 in 2D and 0.58 / r^3 in 3D, measured).
/// The random ones depend only on seed.
template <int dim>
std::vector<Vec<double, dim>> sample_shape(const Shape<dim>& shape, double dx, double particles_per_cell,
                                           Sampling sampling = Sampling::grid, std::uint64_t seed = 1);

}  // namespace matpoint
