#include "matpoint/geometry/mesh.h"

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/exceptions.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/compute_normal.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

namespace matpoint {

namespace PMP = CGAL::Polygon_mesh_processing;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using Primitive = CGAL::AABB_face_graph_triangle_primitive<SurfaceMesh>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

namespace {
Point to_point(const Vec<double, 3>& v) { return Point(v[0], v[1], v[2]); }
}  // namespace

TriangleMesh load_triangle_mesh(const std::string& path) {
    if (!std::filesystem::exists(path)) throw MeshError(path + ": no such mesh file");
    Assimp::Importer importer;
    // Keep positions only: normals, UVs and colours would stop nothing here but cost memory.
    // ValidateDataStructure runs first and turns a malformed file (a face without indices, an index
    // past the vertices) into an error: Debian's assimp aborts on it in Triangulate otherwise
    // (found by fuzz/fuzz_mesh.cpp).
    const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure | aiProcess_Triangulate |
                                                       aiProcess_PreTransformVertices | aiProcess_JoinIdenticalVertices);
    if (!scene || !scene->mRootNode)
        throw MeshError(path + ": cannot read mesh: " + std::string(importer.GetErrorString()));
    TriangleMesh out;
    std::map<std::array<double, 3>, int> weld;
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
        const aiMesh* mesh = scene->mMeshes[m];
        std::vector<int> index(mesh->mNumVertices);
        for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
            const aiVector3D& p = mesh->mVertices[v];
            const std::array<double, 3> key = {double(p.x), double(p.y), double(p.z)};
            auto [it, added] = weld.emplace(key, int(out.vertices.size()));
            if (added) out.vertices.emplace_back(key[0], key[1], key[2]);
            index[v] = it->second;
        }
        for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
            const aiFace& face = mesh->mFaces[f];
            if (face.mNumIndices != 3) continue;  // points and lines bound nothing
            for (unsigned k = 0; k < 3; ++k)
                if (face.mIndices[k] >= mesh->mNumVertices)
                    throw MeshError(path + ": face " + std::to_string(f) + " indexes vertex " +
                                    std::to_string(face.mIndices[k]) + " of " + std::to_string(mesh->mNumVertices));
            out.faces.push_back({index[face.mIndices[0]], index[face.mIndices[1]], index[face.mIndices[2]]});
        }
    }
    if (out.faces.empty()) throw MeshError(path + ": mesh has no triangles");
    for (const auto& v : out.vertices)
        if (!v.allFinite()) throw MeshError(path + ": mesh has non-finite vertex coordinates");
    return out;
}

Mat<double, 3> MeshTransform::rotation() const {
    const Vec<double, 3> r = rotate_degrees * (std::numbers::pi / 180.0);
    return (Eigen::AngleAxisd(r[2], Vec<double, 3>::UnitZ()) * Eigen::AngleAxisd(r[1], Vec<double, 3>::UnitY()) *
            Eigen::AngleAxisd(r[0], Vec<double, 3>::UnitX()))
        .toRotationMatrix();
}

void transform_mesh(TriangleMesh& mesh, const MeshTransform& t) {
    const Mat<double, 3> R = t.rotation();
    for (auto& v : mesh.vertices) v = R * v.cwiseProduct(t.scale) + t.translate;
    // A mirroring scale flips the orientation: keep faces outward.
    if (t.scale.prod() < 0)
        for (auto& f : mesh.faces) std::swap(f[1], f[2]);
}

struct MeshSolid::Impl {
    SurfaceMesh mesh;
    std::unique_ptr<Tree> tree;
    std::unique_ptr<CGAL::Side_of_triangle_mesh<SurfaceMesh, K>> side;
    // Triangles for the winding number: corners a, b, c per face.
    std::vector<std::array<Vec<double, 3>, 3>> triangles;

    double winding_number(const Vec<double, 3>& p) const {
        // Solid angle of each triangle [van Oosterom & Strackee 1983].
        double w = 0;
        for (const auto& t : triangles) {
            const Vec<double, 3> a = t[0] - p, b = t[1] - p, c = t[2] - p;
            const double la = a.norm(), lb = b.norm(), lc = c.norm();
            const double num = a.dot(b.cross(c));
            const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            w += 2.0 * std::atan2(num, den);
        }
        return w / (4.0 * std::numbers::pi);
    }
};

MeshSolid::~MeshSolid() = default;

MeshSolid::MeshSolid(TriangleMesh input, InsideMethod inside, MeshRepair repair, const std::string& name)
    : m_impl(std::make_unique<Impl>()), m_method(inside) {
    // A CGAL precondition a malformed mesh violates is a bad input, not an internal error.
    try {
        build(std::move(input), inside, repair, name);
    } catch (const CGAL::Failure_exception& e) {
        throw MeshError(name + ": CGAL cannot process this mesh (" + e.expression() + " in " + e.library() + ")");
    }
}

namespace {
/// Soup -> consistently oriented surface mesh (CGAL's soup repair drops degenerate faces).
void soup_to_mesh(const TriangleMesh& input, const std::string& name, SurfaceMesh& mesh) {
    std::vector<Point> points;
    for (const auto& v : input.vertices) points.push_back(to_point(v));
    std::vector<std::vector<std::size_t>> polygons;
    for (const auto& f : input.faces) polygons.push_back({std::size_t(f[0]), std::size_t(f[1]), std::size_t(f[2])});
    PMP::repair_polygon_soup(points, polygons);
    // Zero-area triangles (collinear corners) bound nothing.
    std::erase_if(polygons, [&](const std::vector<std::size_t>& f) {
        return f.size() != 3 || CGAL::collinear(points[f[0]], points[f[1]], points[f[2]]);
    });
    if (polygons.empty()) throw MeshError(name + ": degenerate mesh (every triangle has zero area)");
    PMP::orient_polygon_soup(points, polygons);
    PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
}
}  // namespace

void MeshSolid::build(TriangleMesh input, InsideMethod inside, MeshRepair repair, const std::string& name) {
    SurfaceMesh& mesh = m_impl->mesh;
    soup_to_mesh(input, name, mesh);
    m_report.vertices = mesh.number_of_vertices();
    m_report.faces = mesh.number_of_faces();

    std::vector<SurfaceMesh::Halfedge_index> cycles;
    PMP::extract_boundary_cycles(mesh, std::back_inserter(cycles));
    m_report.holes = cycles.size();
    for (auto h : mesh.halfedges())
        if (mesh.is_border(h)) ++m_report.border_edges;

    if (m_report.holes > 0 && inside == InsideMethod::side_of_mesh && repair == MeshRepair::none)
        throw MeshError(name + ": open mesh: " + std::to_string(m_report.border_edges) + " border edges in " +
                        std::to_string(m_report.holes) +
                        " holes (set \"repair\": \"fill_holes\" or \"inside\": \"winding_number\" to sample it anyway)");

    // Winding number: evaluated on the surface as given (holes and all); the soup orientation may be
    // inward, so |w| >= 1/2 is inside.
    for (auto f : mesh.faces()) {
        std::array<Vec<double, 3>, 3> t;
        int k = 0;
        for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
            const Point& q = mesh.point(v);
            t[k++] = Vec<double, 3>(q.x(), q.y(), q.z());
        }
        m_impl->triangles.push_back(t);
    }

    // Repair (also used for the volume of winding-number solids).
    if (m_report.holes > 0) {
        for (auto h : cycles) {
            std::vector<SurfaceMesh::Face_index> patch;
            PMP::triangulate_hole(mesh, h, std::back_inserter(patch));
            if (!patch.empty()) ++m_report.holes_filled;
        }
    }
    m_report.closed = CGAL::is_closed(mesh);
    if (!m_report.closed && inside == InsideMethod::side_of_mesh)
        throw MeshError(name + ": hole filling left the mesh open (" + std::to_string(m_report.holes - m_report.holes_filled) +
                        " holes unfilled); try \"inside\": \"winding_number\"");
    // Outward: a positive signed volume. (PMP::is_outward_oriented asserts on flat or degenerate
    // extreme vertices, which fuzz/fuzz_mesh.cpp found; the signed volume is defined for any
    // closed mesh.)
    const double signed_volume = m_report.closed ? PMP::volume(mesh) : 0.0;
    if (signed_volume < 0) PMP::reverse_face_orientations(mesh);
    m_volume = std::abs(signed_volume);
    if (m_report.closed && !(m_volume > 0)) throw MeshError(name + ": degenerate mesh (zero volume)");

    {
        std::vector<std::pair<SurfaceMesh::Face_index, SurfaceMesh::Face_index>> pairs;
        PMP::self_intersections(mesh, std::back_inserter(pairs));
        m_report.self_intersections = pairs.size();
    }

    m_min = Vec<double, 3>::Constant(1e300);
    m_max = Vec<double, 3>::Constant(-1e300);
    for (auto v : mesh.vertices()) {
        const Point& q = mesh.point(v);
        const Vec<double, 3> x(q.x(), q.y(), q.z());
        m_min = m_min.cwiseMin(x);
        m_max = m_max.cwiseMax(x);
    }
    m_impl->tree = std::make_unique<Tree>(faces(mesh).first, faces(mesh).second, mesh);
    m_impl->tree->build();
    m_impl->tree->accelerate_distance_queries();
    m_impl->tree->squared_distance(Point(m_min[0], m_min[1], m_min[2]));  // builds the search tree now, not in a query
    if (m_report.closed) m_impl->side = std::make_unique<CGAL::Side_of_triangle_mesh<SurfaceMesh, K>>(*m_impl->tree);
}

bool MeshSolid::inside(const Vec<double, 3>& p) const {
    if (m_method == InsideMethod::winding_number) return std::abs(m_impl->winding_number(p)) >= 0.5;
    return (*m_impl->side)(to_point(p)) != CGAL::ON_UNBOUNDED_SIDE;
}

std::vector<char> MeshSolid::inside(const std::vector<Vec<double, 3>>& points) const {
    std::vector<char> out(points.size(), 0);
    if (m_method == InsideMethod::winding_number) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 64), [&](const auto& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) out[i] = std::abs(m_impl->winding_number(points[i])) >= 0.5;
        });
    } else {
        // The tree is built and shared read-only; each thread gets its own side tester, whose ray
        // casting keeps a random generator of its own.
        using Side = CGAL::Side_of_triangle_mesh<SurfaceMesh, K>;
        tbb::enumerable_thread_specific<std::unique_ptr<Side>> sides;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 256), [&](const auto& r) {
            auto& side = sides.local();
            if (!side) side = std::make_unique<Side>(*m_impl->tree);
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                out[i] = (*side)(to_point(points[i])) != CGAL::ON_UNBOUNDED_SIDE;
        });
    }
    return out;
}

double MeshSolid::signed_distance(const Vec<double, 3>& p) const {
    const double d = std::sqrt(m_impl->tree->squared_distance(to_point(p)));
    if (!m_report.closed) return d;
    return inside(p) ? -d : d;
}

bool MeshSolid::segment_hit(const Vec<double, 3>& a, const Vec<double, 3>& b, Vec<double, 3>& normal) const {
    if ((a - b).squaredNorm() == 0) return false;
    const K::Segment_3 s(to_point(a), to_point(b));
    const auto hit = m_impl->tree->any_intersected_primitive(s);
    if (!hit) return false;
    const K::Vector_3 n = PMP::compute_face_normal(*hit, m_impl->mesh);
    normal = Vec<double, 3>(n.x(), n.y(), n.z());
    return true;
}

}  // namespace matpoint
