// Mesh bodies with the real meshes in ../shared/meshes (see its README for closedness and counts):
// each loads, the sampled body has mass = density x CGAL volume, every particle is inside, open
// meshes are refused or repaired as asked. Skips cleanly when the folder is absent.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <numbers>

#include "matpoint/core/errors.h"
#include "matpoint/geometry/mesh.h"
#include "matpoint/geometry/shapes.h"
#include "matpoint/scene/scene_loader.h"

using namespace matpoint;
namespace fs = std::filesystem;

namespace {

const fs::path shared_meshes = fs::path(MATPOINT_SOURCE_DIR) / ".." / "shared" / "meshes";

bool have_shared() {
    if (fs::exists(shared_meshes / "README.md")) return true;
    WARN("skipped: " << shared_meshes << " is absent");
    return false;
}

/// A 3D scene with one mesh body of the given shape JSON, in a domain around the mesh.
nlohmann::json mesh_scene(const nlohmann::json& shape, double dx, const std::string& sampling = "grid") {
    return {{"dim", 3},
            {"domain", {{"min", {-1, -1, -1}}, {"max", {1, 1, 1}}}},
            {"dx", dx},
            {"end_time", 0.1},
            {"bodies",
             {{{"name", "body"}, {"material", "jelly"}, {"sampling", sampling}, {"particles_per_cell", 8},
               {"shape", shape}}}}};
}

std::string load_error(const nlohmann::json& scene) {
    try {
        load_scene_json(scene, MATPOINT_SOURCE_DIR "/scenes/mesh_test.json");
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST_CASE("mesh: generated meshes are closed and their volumes converge to the analytic ones", "[geometry][mesh][3d]") {
    // Icosphere volume error shrinks ~4x per subdivision (inscribed polyhedron, O(h^2)).
    const MeshSolid s4(make_icosphere(1.0, 4), InsideMethod::side_of_mesh, MeshRepair::none, "ico");
    CHECK(s4.closed());
    CHECK(s4.volume() == Approx(4.0 / 3.0 * std::numbers::pi).epsilon(0.01));
    const MeshSolid torus(make_torus(0.3, 0.1, 96, 48), InsideMethod::side_of_mesh, MeshRepair::none, "torus");
    CHECK(torus.volume() == Approx(2 * std::numbers::pi * std::numbers::pi * 0.3 * 0.01).epsilon(0.01));
    CHECK(!torus.inside(Vec<double, 3>(0, 0, 0)));  // the hole
    CHECK(torus.inside(Vec<double, 3>(0.3, 0, 0)));
    const MeshSolid box(make_box_mesh(Vec<double, 3>(0, 0, 0), Vec<double, 3>(1, 2, 3)), InsideMethod::side_of_mesh,
                        MeshRepair::none, "box");
    CHECK(box.volume() == Approx(6.0).epsilon(1e-12));
    CHECK(box.signed_distance(Vec<double, 3>(0.5, 1, 1.5)) == Approx(-0.5));
    const MeshSolid cap(make_capsule(0.1, 0.2, 48), InsideMethod::side_of_mesh, MeshRepair::none, "capsule");
    CHECK(cap.closed());
    CHECK(cap.volume() == Approx(std::numbers::pi * 0.01 * 0.4 + 4.0 / 3.0 * std::numbers::pi * 0.001).epsilon(0.01));
}

TEST_CASE("mesh: closed shared meshes load, mass = density x volume, every particle inside", "[geometry][mesh][3d]") {
    if (!have_shared()) return;
    struct Case {
        const char* file;
        double scale;
        std::size_t self_intersections;
    };
    for (const Case& c : {Case{"stanford-bunny-closed.obj", 6.0, 0}, Case{"spot_triangulated.obj", 0.5, 0},
                          Case{"bob_tri.obj", 0.5, 0}, Case{"blub.glb", 0.4, 0}, Case{"utah_teapot.stl", 0.05, 35}}) {
        INFO(c.file);
        nlohmann::json shape = {{"type", "mesh"}, {"path", (shared_meshes / c.file).string()}, {"scale", c.scale}};
        // Centre the mesh in the domain: translate by minus its scaled bounds centre.
        TriangleMesh m = load_triangle_mesh((shared_meshes / c.file).string());
        Vec<double, 3> lo = Vec<double, 3>::Constant(1e9), hi = -lo;
        for (const auto& v : m.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
        const Vec<double, 3> centre = -0.5 * c.scale * (lo + hi);
        shape["translate"] = {centre[0], centre[1], centre[2]};
        AnyScene any = load_scene_json(mesh_scene(shape, 0.04), MATPOINT_SOURCE_DIR "/scenes/mesh_test.json");
        auto& s = std::get<LoadedScene<3>>(any);
        const auto& p = s.sim->particles();
        REQUIRE(p.size() > 100);
        // The shape as the loader built it, to recompute the volume and the inside test.
        MeshTransform t;
        t.scale.setConstant(c.scale);
        t.translate = centre;
        transform_mesh(m, t);
        const MeshSolid solid(m, InsideMethod::side_of_mesh, MeshRepair::none, c.file);
        CHECK(solid.report().self_intersections == c.self_intersections);
        double mass = 0;
        std::vector<Vec<double, 3>> xs;
        for (std::size_t i = 0; i < p.size(); ++i) mass += p.m[i], xs.push_back(p.x[i]);
        CHECK(std::abs(mass - 1000.0 * solid.volume()) < 1e-9 * mass);
        const auto in = solid.inside(xs);
        CHECK(std::count(in.begin(), in.end(), 1) == std::ptrdiff_t(xs.size()));
        // Lattice estimate of the volume, (number of particles) x (lattice cell volume): an
        // independent check of the inside test. Its error is the surface layer of lattice cells
        // that is half in, half out: measured 0.3-2.3% for these meshes at this spacing.
        const double lattice_volume = double(p.size()) * std::pow(0.04, 3) / 8.0;
        CHECK(lattice_volume == Approx(solid.volume()).epsilon(0.05));
    }
}

TEST_CASE("mesh: open meshes are refused with border edges and holes, or repaired as asked", "[geometry][mesh][3d]") {
    if (!have_shared()) return;
    const std::string bunny = (shared_meshes / "bun_zipper.ply").string();
    nlohmann::json shape = {{"type", "mesh"}, {"path", bunny}, {"scale", 4.0}, {"translate", {0.07, -0.45, 0}}};
    const std::string e = load_error(mesh_scene(shape, 0.06));
    CHECK(e.find("/bodies/0/shape/path: ") != std::string::npos);
    CHECK(e.find("open mesh: 223 border edges in 5 holes") != std::string::npos);
    CHECK(e.find('\n') == std::string::npos);

    shape["repair"] = "fill_holes";
    AnyScene repaired = load_scene_json(mesh_scene(shape, 0.06), MATPOINT_SOURCE_DIR "/scenes/mesh_test.json");
    const std::size_t n_repaired = std::get<LoadedScene<3>>(repaired).sim->particles().size();
    shape.erase("repair");
    shape["inside"] = "winding_number";
    AnyScene wound = load_scene_json(mesh_scene(shape, 0.06), MATPOINT_SOURCE_DIR "/scenes/mesh_test.json");
    const std::size_t n_wound = std::get<LoadedScene<3>>(wound).sim->particles().size();
    INFO("particles: fill_holes " << n_repaired << ", winding_number " << n_wound);
    CHECK(n_repaired > 1000);  // 8 ppc at dx = 0.06 in a 0.03 m^3 bunny
    CHECK(double(n_wound) == Approx(double(n_repaired)).epsilon(0.03));  // the same solid, two ways

    const std::string blub = (shared_meshes / "blub_open.obj").string();
    const std::string e2 = load_error(mesh_scene({{"type", "mesh"}, {"path", blub}, {"scale", 0.4}}, 0.04));
    CHECK(e2.find("open mesh: 64 border edges in 1 holes") != std::string::npos);
}

TEST_CASE("mesh: missing, unreadable and empty files are one-line errors", "[geometry][mesh][3d]") {
    const fs::path dir = fs::temp_directory_path();
    CHECK(load_error(mesh_scene({{"type", "mesh"}, {"path", "/no/such/file.obj"}}, 0.05)) ==
          MATPOINT_SOURCE_DIR "/scenes/mesh_test.json: /bodies/0/shape/path: /no/such/file.obj: no such mesh file");
    std::ofstream(dir / "matpoint_garbage.obj") << "this is not a mesh\n";
    const std::string e1 = load_error(mesh_scene({{"type", "mesh"}, {"path", (dir / "matpoint_garbage.obj").string()}}, 0.05));
    CHECK(e1.find("/bodies/0/shape/path: ") != std::string::npos);
    CHECK(e1.find('\n') == std::string::npos);
    std::ofstream(dir / "matpoint_flat.obj") << "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";
    const std::string e2 = load_error(mesh_scene({{"type", "mesh"}, {"path", (dir / "matpoint_flat.obj").string()}}, 0.05));
    CHECK(e2.find("degenerate") != std::string::npos);
    nlohmann::json s2 = mesh_scene({{"type", "mesh"}, {"path", "x.obj"}}, 0.05);
    s2["dim"] = 2;
    s2["domain"] = {{"min", {0, 0}}, {"max", {1, 1}}};
    CHECK(load_error(s2).find("mesh shapes need a 3D scene") != std::string::npos);
}

TEST_CASE("mesh: malformed files found by fuzz/fuzz_mesh.cpp are MeshErrors, not aborts", "[geometry][mesh][3d]") {
    // An OFF face with no vertices (" 0 3 2"): assimp's Triangulate step asserted and aborted the
    // process until ValidateDataStructure ran first.
    const fs::path f = fs::temp_directory_path() / "matpoint_fuzz_empty_face.off";
    std::ofstream(f) << "OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n 0 3 2\n3 1 2 3\n";
    CHECK_THROWS_AS(load_triangle_mesh(f.string()), MeshError);
    // A mangled cube OBJ whose extreme vertex has collinear neighbours: CGAL's is_outward_oriented
    // asserted (an uncaught CGAL::Assertion_exception); the orientation now comes from the signed
    // volume, and any CGAL failure is a MeshError.
    const fs::path h = fs::temp_directory_path() / "matpoint_fuzz_collinear.obj";
    {
        static const char text[] = "\xdd""\xe9""matpoin.5 0.5\n"
        "v 0.5 -0.5 0.5\n"
        "v -0.5 iangles, closed\n"
        "v -0.5 -0.5 -0.5\n"
        "v 0.5 -0.5 -0.5\n"
        "v -0.5 0.5 -0\xca""\xca""\n"
        "v 0.5 0.5 -0.5\n"
        "v -0.5 -0.5 0.5\n"
        "v 0.5 -0.5 0.5\n"
        "v -0.5 0.5 cob\n"
        "v 0.5 0.5 0.5\n"
        "f 1 3 4\n"
        "f 1 4 2\n"
        "f 5 6 8\n"
        "f 5 8 7\n"
        "f 1 2 6\n"
        "f 1 6 5\n"
        "f 3 7 8\n"
        "f 3 8 4\n"
        "f 1 5 7\n"
        "\xa3""\xdf""1 7 3\n"
        "f 2 4 8\n"
        "f 2 8 6\n"
        "";
        std::ofstream(h, std::ios::binary).write(text, sizeof text - 1);
    }
    for (const auto inside : {InsideMethod::side_of_mesh, InsideMethod::winding_number})
        for (const auto repair : {MeshRepair::none, MeshRepair::fill_holes}) {
            try {
                MeshSolid solid(load_triangle_mesh(h.string()), inside, repair, "collinear");
                CHECK(solid.volume() >= 0);
            } catch (const MeshError&) {
            }
        }
    // An index past the vertices: assimp's OFF reader clamps it; whatever comes back indexes
    // only vertices that exist.
    const fs::path g = fs::temp_directory_path() / "matpoint_fuzz_bad_index.off";
    std::ofstream(g) << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
    try {
        const TriangleMesh m = load_triangle_mesh(g.string());
        for (const auto& face : m.faces)
            for (int v : face) CHECK((v >= 0 && std::size_t(v) < m.vertices.size()));
    } catch (const MeshError&) {
    }
}

TEST_CASE("sampling: jittered and Poisson-disk bodies keep the exact mass, the seed makes them reproducible",
          "[long][geometry][2d][3d]") {
    Shape<2> disk;
    disk.type = ShapeType::sphere;
    disk.center = Vec<double, 2>(0.5, 0.5);
    disk.radius = 0.3;
    for (Sampling s : {Sampling::grid, Sampling::jittered, Sampling::poisson}) {
        const auto a = sample_shape(disk, 0.01, 4, s, 7), b = sample_shape(disk, 0.01, 4, s, 7);
        CHECK(a == b);
        // Density within 10% of ppc / dx^2 (Poisson-disk: the packing constant is empirical).
        CHECK(double(a.size()) == Approx(4 * disk.volume() / 1e-4).epsilon(0.10));
        for (const auto& x : a) CHECK(disk.inside(x));
    }
    const auto p1 = sample_shape(disk, 0.01, 4, Sampling::poisson, 1), p2 = sample_shape(disk, 0.01, 4, Sampling::poisson, 2);
    CHECK(p1 != p2);
    // Blue noise: no two Poisson-disk samples closer than r = sqrt(0.62 / density).
    const double r = std::sqrt(0.62 / (4 / 1e-4));
    double dmin = 1e9;
    for (std::size_t i = 0; i < p1.size(); ++i)
        for (std::size_t j = i + 1; j < p1.size(); ++j) dmin = std::min(dmin, (p1[i] - p1[j]).norm());
    CHECK(dmin >= r * (1 - 1e-12));
    Shape<3> ball;
    ball.type = ShapeType::sphere;
    ball.center = Vec<double, 3>::Constant(0.5);
    ball.radius = 0.2;
    CHECK(double(sample_shape(ball, 0.02, 8, Sampling::poisson, 3).size()) == Approx(8 * ball.volume() / 8e-6).epsilon(0.10));
}
