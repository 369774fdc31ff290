// Exports: PLY and VTK parse back to the same particles; the OpenVDB level set of a ball of fluid
// particles (and its OBJ mesh) encloses the ball's volume.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "../output_helpers.h"
#include "matpoint/core/errors.h"
#include "matpoint/export/exports.h"

using namespace matpoint;
namespace fs = std::filesystem;

namespace {

std::string read_bytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

template <class V>
V get(const std::string& bytes, std::size_t at) {
    V v;
    REQUIRE(at + sizeof(V) <= bytes.size());
    std::memcpy(&v, bytes.data() + at, sizeof(V));
    return v;
}

/// A PLY reader for what the writer promises (binary little endian, one vertex element): the
/// property names in order and their values per vertex, all as doubles.
struct Ply {
    std::vector<std::string> names;
    std::vector<std::vector<double>> rows;
};
Ply read_ply(const fs::path& p) {
    const std::string bytes = read_bytes(p);
    const std::size_t end = bytes.find("end_header\n");
    REQUIRE(end != std::string::npos);
    std::istringstream header(bytes.substr(0, end));
    std::string line, word;
    std::getline(header, line);
    REQUIRE(line == "ply");
    std::size_t n = 0;
    std::vector<std::string> types;
    Ply ply;
    while (std::getline(header, line)) {
        std::istringstream l(line);
        l >> word;
        if (word == "format") {
            l >> word;
            REQUIRE(word == "binary_little_endian");
        } else if (word == "element") {
            l >> word >> n;
            REQUIRE(word == "vertex");
        } else if (word == "property") {
            std::string type, name;
            l >> type >> name;
            types.push_back(type);
            ply.names.push_back(name);
        }
    }
    std::size_t at = end + std::strlen("end_header\n");
    for (std::size_t i = 0; i < n; ++i) {
        std::vector<double> row;
        for (const std::string& t : types) {
            if (t == "double") row.push_back(get<double>(bytes, at)), at += 8;
            else if (t == "int") row.push_back(get<std::int32_t>(bytes, at)), at += 4;
            else if (t == "uint") row.push_back(get<std::uint32_t>(bytes, at)), at += 4;
            else FAIL("unexpected PLY type " << t);
        }
        ply.rows.push_back(row);
    }
    CHECK(at == bytes.size());
    return ply;
}

/// The appended arrays of a .vtp by name, as doubles, and the declared point count.
struct Vtp {
    std::size_t points = 0;
    std::map<std::string, std::vector<double>> arrays;
};
Vtp read_vtp(const fs::path& p) {
    const std::string bytes = read_bytes(p);
    const std::size_t data = bytes.find("<AppendedData encoding=\"raw\">");
    REQUIRE(data != std::string::npos);
    const std::size_t base = bytes.find('_', data) + 1;
    Vtp v;
    const std::size_t piece = bytes.find("NumberOfPoints=\"");
    v.points = std::stoul(bytes.substr(piece + 16));
    auto attr = [&](const std::string& tag, const char* key) {
        const std::size_t k = tag.find(std::string(key) + "=\"");
        REQUIRE(k != std::string::npos);
        const std::size_t s = k + std::strlen(key) + 2;
        return tag.substr(s, tag.find('"', s) - s);
    };
    for (std::size_t at = bytes.find("<DataArray"); at < data; at = bytes.find("<DataArray", at + 1)) {
        const std::string tag = bytes.substr(at, bytes.find('>', at) - at);
        if (tag.find("format=\"appended\"") == std::string::npos) continue;
        const std::string type = attr(tag, "type"), name = attr(tag, "Name");
        std::size_t off = base + std::stoul(attr(tag, "offset"));
        const auto size = get<std::uint64_t>(bytes, off);
        off += 8;
        std::vector<double>& out = v.arrays[name];
        const std::size_t width = type == "Int32" ? 4 : 8;
        for (std::size_t k = 0; k < size / width; ++k) {
            if (type == "Float64") out.push_back(get<double>(bytes, off + 8 * k));
            else if (type == "Int64") out.push_back(double(get<std::int64_t>(bytes, off + 8 * k)));
            else if (type == "Int32") out.push_back(get<std::int32_t>(bytes, off + 4 * k));
            else FAIL("unexpected VTK type " << type);
        }
    }
    return v;
}

template <int dim>
ParticleSet<double, dim> moving_particles(bool with_plastic) {
    ParticleSet<double, dim> p;
    Vec<double, dim> lo = Vec<double, dim>::Constant(0.1), hi = Vec<double, dim>::Constant(0.2);
    test::add_lattice<dim>(p, lo, hi, 0.025, 1000, 0, 1, [](const auto&) { return true; },
                           [](const Vec<double, dim>& x) { return Vec<double, dim>(3 * x); });
    test::add_lattice<dim>(p, lo + Vec<double, dim>::Constant(0.5), hi + Vec<double, dim>::Constant(0.5), 0.025, 800,
                           1, 0, [](const auto&) { return true; });
    for (std::size_t i = 0; i < p.size(); ++i) p.J[i] = 1 - 0.001 * double(i);
    if (with_plastic) {  // a plastic model's state (snow's J_p, say)
        p.plastic.resize(p.size());
        for (std::size_t i = 0; i < p.size(); ++i) p.plastic[i] = 0.9 + 1e-4 * double(i);
    }
    p.permute([&] {
        std::vector<std::uint32_t> perm(p.size());
        for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = std::uint32_t((i * 7) % perm.size());
        return perm;
    }());  // storage order differs from id order; the cache holds id order
    return p;
}

const char* scene_3d = R"({"dim": 3, "domain": {"min": [0, 0, 0], "max": [1, 1, 1]}, "gravity": [0, -9.81, 0],
  "bodies": [{"name": "pool", "material": {"name": "water", "model": "volumetric_fluid", "density": 1000}},
             {"name": "cube", "material": {"name": "jelly", "model": "neo_hookean", "density": 800}}]})";

template <int dim>
void check_point_exports(bool with_plastic) {
    const ParticleSet<double, dim> p = moving_particles<dim>(with_plastic);
    const fs::path dir =
        fs::temp_directory_path() / ("matpoint_test_export_" + std::to_string(dim) + (with_plastic ? "_plastic" : ""));
    const std::string h5 = test::write_cache<dim>(dir, {p, p}, scene_3d, {"water", "jelly"}, {"pool", "cube"});
    const CacheScene scene = read_cache_scene(dir.string());
    const FrameData f = read_frame(h5, 1);
    REQUIRE(f.plastic.empty() == !with_plastic);
    write_ply(f, scene, (dir / "f.ply").string());
    write_vtp(f, scene, (dir / "f.vtp").string());
    write_pvd({{0.0, "a.vtp"}, {0.1, "f.vtp"}}, (dir / "s.pvd").string());

    const Ply ply = read_ply(dir / "f.ply");
    std::vector<std::string> names{"x", "y", "z", "vx", "vy", "vz", "mass", "J", "material", "body", "id"};
    if (with_plastic) names.insert(names.begin() + 8, "plastic");
    REQUIRE(ply.names == names);
    const std::size_t k = with_plastic ? 9 : 8;  // the column of material
    REQUIRE(ply.rows.size() == f.n);
    const Vtp vtp = read_vtp(dir / "f.vtp");
    REQUIRE(vtp.points == f.n);
    for (std::size_t i = 0; i < f.n; ++i) {
        const std::vector<double>& r = ply.rows[i];
        for (int a = 0; a < 3; ++a) {
            const double x = a < dim ? f.position[i * dim + std::size_t(a)] : 0.0;
            const double v = a < dim ? f.velocity[i * dim + std::size_t(a)] : 0.0;
            CHECK(r[std::size_t(a)] == x);
            CHECK(r[3 + std::size_t(a)] == v);
            CHECK(vtp.arrays.at("Points")[3 * i + std::size_t(a)] == x);
            CHECK(vtp.arrays.at("velocity")[3 * i + std::size_t(a)] == v);
        }
        CHECK(r[6] == f.mass[i]);
        CHECK(r[7] == f.J[i]);
        if (with_plastic) {
            CHECK(r[8] == f.plastic[i]);
            CHECK(vtp.arrays.at("plastic")[i] == f.plastic[i]);
        }
        CHECK(r[k] == f.material[i]);
        CHECK(r[k + 1] == f.body[i]);
        CHECK(r[k + 2] == double(f.id[i]));
        CHECK(vtp.arrays.at("mass")[i] == f.mass[i]);
        CHECK(vtp.arrays.at("J")[i] == f.J[i]);
        CHECK(vtp.arrays.at("material")[i] == f.material[i]);
        CHECK(vtp.arrays.at("body")[i] == f.body[i]);
        CHECK(vtp.arrays.at("id")[i] == double(f.id[i]));
        CHECK(vtp.arrays.at("connectivity")[i] == double(i));
        CHECK(vtp.arrays.at("offsets")[i] == double(i + 1));
    }
    const std::string pvd = read_bytes(dir / "s.pvd");
    CHECK(pvd.find("timestep=\"0.10000000000000001\"") != std::string::npos);
    CHECK(pvd.find("file=\"f.vtp\"") != std::string::npos);
}

double signed_volume(const TriangleMesh& m) {
    double v = 0;
    for (const auto& f : m.faces)
        v += m.vertices[std::size_t(f[0])].dot(m.vertices[std::size_t(f[1])].cross(m.vertices[std::size_t(f[2])])) / 6;
    return v;
}

}  // namespace

TEST_CASE("export: PLY and VTK files parse back to the cache's particles, bit for bit, with the plastic state where "
          "the cache has one",
          "[io][export][2d][3d]") {
    for (const bool with_plastic : {false, true}) {
        check_point_exports<2>(with_plastic);
        check_point_exports<3>(with_plastic);
    }
}

TEST_CASE("export: the level set of a ball of fluid particles encloses the ball's volume", "[io][export][3d]") {
    // Ball R = 0.1 m sampled at h = 0.01 m (4169 particles): the surface, the 1/2 contour of the
    // particles' volume fraction, should enclose their volume N h^3, which is the ball's to 0.5%.
    // 5% is the requirement; the coarse band (2 voxels per spacing) is what limits it.
    const double R = 0.1, h = 0.01;
    ParticleSet<double, 3> p;
    test::add_lattice<3>(p, {0.3, 0.3, 0.3}, {0.5, 0.5, 0.5}, h, 1000, 0, 0,
                         [&](const Vec<double, 3>& x) { return (x - Vec<double, 3>::Constant(0.4)).norm() < R; });
    // A jelly cube that must stay out of the fluid surface.
    test::add_lattice<3>(p, {0.7, 0.7, 0.7}, {0.8, 0.8, 0.8}, h, 800, 1, 1, [](const auto&) { return true; });
    const fs::path dir = fs::temp_directory_path() / "matpoint_test_export_vdb";
    const std::string h5 = test::write_cache<3>(dir, {p}, scene_3d, {"water", "jelly"}, {"pool", "cube"}, 0.02);
    const CacheScene scene = read_cache_scene(dir.string());
    const FrameData f = read_frame(h5, 0);
    const double ball = 4.0 / 3.0 * M_PI * R * R * R;
    const std::size_t fluid = surface_particles(f, scene, false).size();
    REQUIRE(fluid == p.size() - 1000);
    CHECK(std::abs(double(fluid) * h * h * h - ball) / ball < 0.01);

    const SurfaceSummary s = write_surface(f, scene, SurfaceSettings{}, (dir / "f.vdb").string(), (dir / "f.obj").string());
    CHECK(s.particles == fluid);
    CHECK(s.voxel_size == Approx(0.5 * h).epsilon(1e-6));
    const TriangleMesh from_vdb = read_vdb_surface((dir / "f.vdb").string());
    const TriangleMesh from_obj = load_triangle_mesh((dir / "f.obj").string());  // through assimp
    const double v_vdb = signed_volume(from_vdb), v_obj = signed_volume(from_obj);
    INFO("ball " << ball << " m^3, vdb surface " << v_vdb << ", obj " << v_obj);
    CHECK(std::abs(v_vdb - ball) / ball < 0.05);
    CHECK(std::abs(v_obj - ball) / ball < 0.05);
    // Outward normals (positive volume) and only the ball: every vertex within a spacing of its sphere.
    for (const auto& x : from_obj.vertices) CHECK(std::abs((x - Vec<double, 3>::Constant(0.4)).norm() - R) < h);

    // Every particle (--particles all) adds the cube: 0.1^3 m^3 more.
    SurfaceSettings all;
    all.all_particles = true;
    write_surface(f, scene, all, "", (dir / "all.obj").string());
    const double v_all = signed_volume(load_triangle_mesh((dir / "all.obj").string()));
    CHECK(std::abs(v_all - ball - 1e-3) / (ball + 1e-3) < 0.05);

    // 2D caches have no surface.
    ParticleSet<double, 2> q;
    test::add_lattice<2>(q, {0.1, 0.1}, {0.2, 0.2}, h, 1000, 0, 0, [](const auto&) { return true; });
    const std::string h5_2d = test::write_cache<2>(dir / "2d", {q}, scene_3d, {"water"}, {"pool"});
    CHECK_THROWS_AS(write_surface(read_frame(h5_2d, 0), read_cache_scene(h5_2d), SurfaceSettings{}, "", ""), InputError);
}
