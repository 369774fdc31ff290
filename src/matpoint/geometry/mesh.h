#pragma once
/// Triangle meshes: loading (assimp), welding, and the solid they bound (CGAL): inside tests,
/// exact volume, repair, signed distance and segment queries for colliders.
#include <array>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "matpoint/core/types.h"

namespace matpoint {

/// A mesh problem (unreadable, empty, open, degenerate). The scene loader adds file and pointer.
class MeshError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Indexed triangle soup.
struct TriangleMesh {
    std::vector<Vec<double, 3>> vertices;
    std::vector<std::array<int, 3>> faces;
};

/// Loads every triangle of every mesh in the file with assimp (OBJ, STL, PLY, OFF, glTF/GLB, FBX, ...),
/// node transforms applied, then welds vertices with identical positions (texture and normal seams
/// otherwise split a closed surface into pieces). Throws MeshError.
TriangleMesh load_triangle_mesh(const std::string& path);

/// x' = R (S x) + t with S = diag(scale), R = Rz Ry Rx (degrees about x, then y, then z).
struct MeshTransform {
    Vec<double, 3> scale = Vec<double, 3>::Ones();
    Vec<double, 3> rotate_degrees = Vec<double, 3>::Zero();
    Vec<double, 3> translate = Vec<double, 3>::Zero();
    Mat<double, 3> rotation() const;
};
void transform_mesh(TriangleMesh& mesh, const MeshTransform& t);

enum class InsideMethod { side_of_mesh, winding_number };
enum class MeshRepair { none, fill_holes };

/// What the solid found in its mesh.
struct MeshReport {
    std::size_t vertices = 0, faces = 0;
    std::size_t border_edges = 0, holes = 0;  ///< before repair
    std::size_t holes_filled = 0;
    std::size_t self_intersections = 0;       ///< pairs of intersecting faces
    bool closed = false;                      ///< after repair
};

/// The region bounded by a triangle mesh. Closed meshes use CGAL's Side_of_triangle_mesh; open ones
/// are refused unless repaired (CGAL hole filling) or tested with the generalized winding number
/// w(p) = sum_f Omega_f(p) / 4 pi, inside where w >= 1/2 [Jacobson et al. 2013].
class MeshSolid {
public:
    MeshSolid(TriangleMesh mesh, InsideMethod inside, MeshRepair repair, const std::string& name);
    ~MeshSolid();
    MeshSolid(const MeshSolid&) = delete;
    MeshSolid& operator=(const MeshSolid&) = delete;

    const MeshReport& report() const { return m_report; }
    const Vec<double, 3>& bounds_min() const { return m_min; }
    const Vec<double, 3>& bounds_max() const { return m_max; }
    /// Exact volume of the closed (or repaired) mesh, CGAL's PMP::volume [m^3]. For winding-number
    /// solids of open meshes: the volume of the mesh closed by hole filling.
    double volume() const { return m_volume; }
    bool closed() const { return m_report.closed; }

    /// Inside test for many points at once (parallel); true on the boundary.
    std::vector<char> inside(const std::vector<Vec<double, 3>>& points) const;
    bool inside(const Vec<double, 3>& p) const;
    /// Distance to the surface, negative inside (closed meshes); unsigned for open ones.
    double signed_distance(const Vec<double, 3>& p) const;
    /// First face the segment a -> b crosses, if any: returns true and the face's unit normal.
    bool segment_hit(const Vec<double, 3>& a, const Vec<double, 3>& b, Vec<double, 3>& normal) const;

private:
    void build(TriangleMesh input, InsideMethod inside, MeshRepair repair, const std::string& name);
    struct Impl;
    std::unique_ptr<Impl> m_impl;
    MeshReport m_report;
    Vec<double, 3> m_min, m_max;
    double m_volume = 0;
    InsideMethod m_method;
};

/// Meshes matpoint makes itself (written as OBJ by `matpoint mesh`).
TriangleMesh make_icosphere(double radius, int subdivisions);
TriangleMesh make_torus(double major_radius, double minor_radius, int major_segments, int minor_segments);
TriangleMesh make_capsule(double radius, double half_length, int segments);
TriangleMesh make_box_mesh(const Vec<double, 3>& min, const Vec<double, 3>& max);
void write_obj(const TriangleMesh& mesh, const std::string& path, const std::string& comment);

}  // namespace matpoint
