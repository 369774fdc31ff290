#include "matpoint/scene/scene_loader.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <type_traits>

#include <unistd.h>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/core/json_reader.h"
#include "matpoint/geometry/shapes.h"

namespace matpoint {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json read_json_file(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw InputError(path + ": cannot open file");
    try {
        return json::parse(in);
    } catch (const json::parse_error& e) {
        std::string what = e.what();
        const auto k = what.find("parse error");
        throw InputError(path + ": /: invalid JSON: " + (k == std::string::npos ? what : what.substr(k)));
    }
}

template <int dim>
Vec<double, dim> read_vec(JsonReader& r, const std::string& key) {
    const std::vector<double> v = r.numbers(key, dim);
    Vec<double, dim> out;
    for (int a = 0; a < dim; ++a) out[a] = v[std::size_t(a)];
    return out;
}

template <int dim>
Vec<double, dim> read_vec_or(JsonReader& r, const std::string& key, const Vec<double, dim>& fallback) {
    if (!r.has(key)) {
        r.allow(key);
        return fallback;
    }
    return read_vec<dim>(r, key);
}

std::string vec_text(const double* v, int n) {
    std::string s = "[";
    for (int a = 0; a < n; ++a) s += (a ? ", " : "") + format_number(v[a]);
    return s + "]";
}

/// `scale`: a number or a vector of 3.
Vec<double, 3> read_scale(JsonReader& r) {
    if (!r.has("scale")) return r.allow("scale"), Vec<double, 3>::Ones();
    const nlohmann::json& j = r.at("scale");
    Vec<double, 3> s;
    if (j.is_number()) {
        s.setConstant(r.number("scale"));
    } else {
        s = read_vec<3>(r, "scale");
    }
    if ((s.array() == 0).any()) r.fail("scale", "must not be zero, got " + j.dump());
    return s;
}

template <int dim>
Shape<dim> read_shape(JsonReader r, const std::string& scene_file) {
    Shape<dim> s;
    const std::string type = r.choice("type", {"box", "sphere", "mesh"}, nullptr);
    if (type == "box") {
        s.type = ShapeType::box;
        s.min = read_vec<dim>(r, "min");
        s.max = read_vec<dim>(r, "max");
        if ((s.max.array() <= s.min.array()).any())
            r.fail("max", "every component must exceed min: min " + vec_text(s.min.data(), dim) + ", max " +
                              vec_text(s.max.data(), dim));
    } else if (type == "sphere") {
        s.type = ShapeType::sphere;
        s.center = read_vec<dim>(r, "center");
        s.radius = r.positive("radius");
    } else {
        if constexpr (dim == 2) {
            r.fail("type", "mesh shapes need a 3D scene (\"dim\": 3)");
        } else {
            s.type = ShapeType::mesh;
            const std::string rel = r.string("path");
            const fs::path path = fs::path(rel).is_absolute() ? fs::path(rel) : fs::path(scene_file).parent_path() / rel;
            MeshTransform t;
            t.scale = read_scale(r);
            t.rotate_degrees = read_vec_or<3>(r, "rotate", Vec<double, 3>::Zero());
            t.translate = read_vec_or<3>(r, "translate", Vec<double, 3>::Zero());
            const std::string repair = r.choice("repair", {"none", "fill_holes"}, "none");
            const std::string inside = r.choice("inside", {"mesh", "winding_number"}, "mesh");
            try {
                TriangleMesh mesh = load_triangle_mesh(path.string());
                transform_mesh(mesh, t);
                s.mesh = std::make_shared<const MeshSolid>(
                    std::move(mesh), inside == "winding_number" ? InsideMethod::winding_number : InsideMethod::side_of_mesh,
                    repair == "fill_holes" ? MeshRepair::fill_holes : MeshRepair::none, path.string());
            } catch (const MeshError& e) {
                r.fail("path", e.what());
            }
            const MeshReport& rep = s.mesh->report();
            if (rep.self_intersections > 0)
                std::fprintf(stderr, "matpoint: warning: %s: %s: %s: %zu pairs of self-intersecting triangles (sampled anyway)\n",
                             scene_file.c_str(), r.pointer_of("path").c_str(), path.string().c_str(), rep.self_intersections);
        }
    }
    r.finish();
    return s;
}

BoundaryMode boundary_mode(const std::string& name) {
    return name == "sticky" ? BoundaryMode::sticky : name == "slip" ? BoundaryMode::slip : BoundaryMode::separate;
}

/// `angular_velocity` [rad/s]: a number in 2D (about z), a vector in 3D; zero when absent.
template <int dim>
AngularVec<double, dim> read_angular_velocity(JsonReader& r) {
    AngularVec<double, dim> omega = AngularVec<double, dim>::Zero();
    if (!r.has("angular_velocity")) {
        r.allow("angular_velocity");
    } else if constexpr (dim == 2) {
        omega[0] = r.number("angular_velocity");
    } else {
        omega = read_vec<3>(r, "angular_velocity");
    }
    return omega;
}

/// In the resolved scene a mesh path is absolute, so that the scene reruns from anywhere.
void absolute_mesh_path(nlohmann::json& shape, const std::string& scene_file) {
    if (!shape.contains("path") || !shape["path"].is_string()) return;
    const fs::path rel = shape["path"].get<std::string>();
    shape["path"] = fs::absolute(rel.is_absolute() ? rel : fs::path(scene_file).parent_path() / rel).lexically_normal().string();
}

/// With solver.fluid = "projection", a volumetric_fluid material runs as an incompressible_fluid
/// of the same density and viscosity (its bulk modulus is not needed).
template <class T, int dim>
Material<T, dim> as_solved(Material<T, dim> m, bool projection) {
    if (projection && std::holds_alternative<VolumetricFluid<T, dim>>(m.model)) {
        typename IncompressibleFluid<T, dim>::Params p;
        p.viscosity = double(std::get<VolumetricFluid<T, dim>>(m.model).viscosity);
        m.model = IncompressibleFluid<T, dim>(p);
    }
    return m;
}

/// Named materials: <scene dir>/materials/NAME.json first, then material_search_dir()/NAME.json.
std::string find_material_file(const std::string& scene_file, const std::string& name) {
    const fs::path local = fs::path(scene_file).parent_path() / "materials" / (name + ".json");
    if (fs::exists(local)) return local.string();
    const fs::path global = fs::path(material_search_dir()) / (name + ".json");
    if (fs::exists(global)) return global.string();
    return {};
}

std::string known_materials(const std::string& scene_file) {
    std::set<std::string> names;
    for (const fs::path& dir : {fs::path(scene_file).parent_path() / "materials", fs::path(material_search_dir())}) {
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(dir, ec))
            if (e.path().extension() == ".json") names.insert(e.path().stem().string());
    }
    std::string s;
    for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
    return s;
}

template <class T, int dim>
LoadedScene<dim, T> build(json scene, const std::string& file) {
    using Sim = Simulation<T, dim>;
    LoadedScene<dim, T> out;
    out.info.file = file;
    out.info.dim = dim;
    JsonReader root(scene, file);
    root.integer("dim");
    out.info.name = root.string_or("name", fs::path(file).stem().string());
    root.string_or("description", "");
    json resolved = scene;
    resolved["name"] = out.info.name;

    // ---- domain, grid, time -------------------------------------------------------------------
    JsonReader dom = root.object("domain");
    Domain<double, dim> domain;
    domain.min = read_vec<dim>(dom, "min");
    domain.max = read_vec<dim>(dom, "max");
    if ((domain.max.array() <= domain.min.array()).any()) dom.fail("max", "every component must exceed min");
    const std::string boundary = dom.choice("boundary", {"sticky", "slip", "separate"}, "slip");
    domain.boundary = boundary_mode(boundary);
    domain.friction = dom.positive_or("friction", 0.0, true);
    dom.finish();
    resolved["domain"]["boundary"] = boundary;
    resolved["domain"]["friction"] = domain.friction;

    const double dx = root.positive("dx");
    for (int a = 0; a < dim; ++a) {
        const double cells = (domain.max[a] - domain.min[a]) / dx;
        if (cells < 2) root.fail("dx", "domain is less than 2 cells wide along axis " + std::to_string(a));
        if (cells / SparseGrid<T, dim>::block_width + 2 > double(morton_max_coordinate<dim>()))
            root.fail("dx", "too many cells along axis " + std::to_string(a) + " for the block index");
    }
    const Vec<double, dim> gravity = read_vec_or<dim>(root, "gravity", Vec<double, dim>::Zero());
    out.info.end_time = root.positive("end_time");
    out.info.frame_rate = root.positive_or("frame_rate", 30.0);
    resolved["gravity"] = std::vector<double>(gravity.data(), gravity.data() + dim);
    resolved["frame_rate"] = out.info.frame_rate;

    // ---- solver -------------------------------------------------------------------------------
    SolverSettings solver;
    bool projection_solver = false;  // solver.fluid = "projection": every volumetric_fluid runs projected
    std::string cfl_pointer = "/solver/cfl";
    if (root.has("solver")) {
        JsonReader s = root.object("solver");
        const std::string transfer = s.choice("transfer", {"pic", "flip", "apic"}, "apic");
        solver.transfer = transfer == "pic" ? Transfer::pic : transfer == "flip" ? Transfer::flip : Transfer::apic;
        solver.flip_ratio = s.number_or("flip_ratio", 0.95);
        if (solver.flip_ratio < 0 || solver.flip_ratio > 1)
            s.fail("flip_ratio", "must lie in [0, 1], got " + format_number(solver.flip_ratio));
        const std::string kernel = s.choice("kernel", {"linear", "quadratic", "cubic"}, "quadratic");
        solver.kernel = kernel == "linear" ? KernelType::linear
                        : kernel == "cubic" ? KernelType::cubic
                                            : KernelType::quadratic;
        solver.cfl = s.positive_or("cfl", 0.4);
        if (solver.cfl > 5) s.fail("cfl", "must be at most 5, got " + format_number(solver.cfl));
        cfl_pointer = s.pointer_of("cfl");
        projection_solver = s.choice("fluid", {"mpm", "projection"}, "mpm") == "projection";
        const std::string advection = s.choice("advection", {"euler", "rk2", "rk4"}, "rk2");
        solver.advection = advection == "euler" ? Advection::euler : advection == "rk4" ? Advection::rk4 : Advection::rk2;
        solver.pressure_tolerance = s.positive_or("pressure_tolerance", 1e-6);
        solver.volume_correction = s.positive_or("volume_correction", 0.5, true);
        solver.ghost_fluid = s.choice("free_surface", {"ghost_fluid", "cell"}, "ghost_fluid") == "ghost_fluid";
        solver.dt_max = s.positive_or("dt_max", 1e-3);
        solver.fixed_dt = s.positive_or("dt", 0.0, true);
        s.choice("precision", {"double", "float"}, "double");  // chosen in load_scene_json
        s.finish();
    } else {
        root.allow("solver");
    }
    json& solved = resolved["solver"];
    solved = json::object();
    solved["transfer"] = to_string(solver.transfer);
    solved["flip_ratio"] = solver.flip_ratio;
    solved["kernel"] = solver.kernel == KernelType::linear  ? "linear"
                       : solver.kernel == KernelType::cubic ? "cubic"
                                                            : "quadratic";
    solved["cfl"] = solver.cfl;
    solved["dt_max"] = solver.dt_max;
    if (solver.fixed_dt > 0) resolved["solver"]["dt"] = solver.fixed_dt;
    resolved["solver"]["fluid"] = projection_solver ? "projection" : "mpm";
    resolved["solver"]["advection"] = to_string(solver.advection);
    resolved["solver"]["pressure_tolerance"] = solver.pressure_tolerance;
    resolved["solver"]["volume_correction"] = solver.volume_correction;
    resolved["solver"]["free_surface"] = solver.ghost_fluid ? "ghost_fluid" : "cell";
    resolved["solver"]["precision"] = std::is_same_v<T, float> ? "float" : "double";

    Domain<T, dim> sim_domain;
    sim_domain.min = domain.min.template cast<T>();
    sim_domain.max = domain.max.template cast<T>();
    sim_domain.boundary = domain.boundary;
    sim_domain.friction = T(domain.friction);
    out.sim = std::make_unique<Sim>(sim_domain, T(dx), gravity.template cast<T>(), solver);
    Sim& sim = *out.sim;

    // ---- bodies -------------------------------------------------------------------------------
    std::map<std::string, int> material_index;
    std::vector<JsonReader> bodies = root.object_array("bodies");
    if (bodies.empty()) root.fail("bodies", "a scene needs at least one body");
    std::set<std::string> body_names;
    double expected_particles = 0;
    for (std::size_t bi = 0; bi < bodies.size(); ++bi) {
        JsonReader& b = bodies[bi];
        const std::string name = b.string_or("name", "body" + std::to_string(bi));
        if (!body_names.insert(name).second) b.fail("name", "duplicate body name \"" + name + "\"");

        // Material: a name (file) or an inline object.
        int mat = -1;
        json material_json;
        const json& mj = b.at("material");
        if (mj.is_string()) {
            const std::string mname = mj.get<std::string>();
            if (mname.empty() || mname.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") !=
                                     std::string::npos)
                b.fail("material", "invalid material name \"" + mname + "\"");
            auto it = material_index.find(mname);
            const std::string path = find_material_file(file, mname);
            if (path.empty())
                b.fail("material", "unknown material \"" + mname + "\" (known: " + known_materials(file) + ")");
            material_json = read_json_file(path);
            if (it != material_index.end()) {
                mat = it->second;
            } else {
                JsonReader mr(material_json, path);
                mat = sim.add_material(as_solved<T, dim>(read_material<T, dim>(mr, mname), projection_solver));
                material_index[mname] = mat;
            }
        } else if (mj.is_object()) {
            material_json = mj;
            std::string mname = mj.contains("name") && mj["name"].is_string() ? mj["name"].get<std::string>() : name;
            while (material_index.count(mname)) mname += "_";
            JsonReader mr(mj, file, b.pointer_of("material"));
            mat = sim.add_material(as_solved<T, dim>(read_material<T, dim>(mr, mname), projection_solver));
            material_index[mname] = mat;
        } else {
            b.fail("material", "expected a material name or an object, got " + mj.dump());
        }
        material_json["name"] = sim.materials()[std::size_t(mat)].name;
        resolved["bodies"][bi]["material"] = material_json;
        const Material<T, dim>& material = sim.materials()[std::size_t(mat)];

        const Shape<dim> shape = read_shape<dim>(b.object("shape"), file);
        absolute_mesh_path(resolved["bodies"][bi]["shape"], file);
        const double ppc = b.positive_or("particles_per_cell", double(1 << dim));
        if (ppc < 1 || ppc > 64)
            b.fail("particles_per_cell", "must lie in [1, 64], got " + format_number(ppc));
        const std::string sampling_name = b.choice("sampling", {"grid", "jittered", "poisson"}, "grid");
        const Sampling sampling = sampling_name == "grid"       ? Sampling::grid
                                  : sampling_name == "jittered" ? Sampling::jittered
                                                                : Sampling::poisson;
        const int seed = b.integer_or("seed", 1);
        resolved["bodies"][bi]["sampling"] = sampling_name;
        resolved["bodies"][bi]["seed"] = seed;
        resolved["bodies"][bi]["particles_per_cell"] = ppc;
        const Vec<double, dim> v0 = read_vec_or<dim>(b, "velocity", Vec<double, dim>::Zero());
        const AngularVec<double, dim> omega = read_angular_velocity<dim>(b);
        const std::string initial = b.choice("initial_state", {"rest", "hydrostatic"}, "rest");
        b.finish();
        resolved["bodies"][bi]["name"] = name;
        resolved["bodies"][bi]["initial_state"] = initial;
        resolved["bodies"][bi]["velocity"] = std::vector<double>(v0.data(), v0.data() + dim);
        resolved["bodies"][bi]["angular_velocity"] =
            dim == 2 ? nlohmann::json(omega[0]) : nlohmann::json(std::vector<double>(omega.data(), omega.data() + omega.size()));

        const std::string sp = b.pointer_of("shape");
        if ((shape.bounds_min().array() < domain.min.array()).any() ||
            (shape.bounds_max().array() > domain.max.array()).any())
            throw InputError(file + ": " + sp + ": body \"" + name + "\" extends outside the domain");
        // Refuse before sampling what would not fit: expected particles x bytes per particle, with
        // half again for the grid and the sampling's candidate points.
        expected_particles += shape.volume() * ppc / std::pow(dx, dim);
        {
            const double bytes = expected_particles * double(particle_bytes_per_particle<T, dim>()) * 1.5;
            const double ram = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGE_SIZE));
            if (ram > 0 && bytes > ram)
                throw InputError(file + ": " + b.pointer_of("particles_per_cell") + ": about " +
                                 format_number(expected_particles) + " particles need about " +
                                 format_number(bytes / 1073741824.0) + " GiB, more than this machine's " +
                                 format_number(ram / 1073741824.0) + " GiB (raise dx or lower particles_per_cell)");
            // Particle indices in the grid's blocks are 32-bit; $MATPOINT_MAX_PARTICLES lowers the cap
            // (shared machines, the fuzzer).
            double cap = 4294967295.0;
            if (const char* env = std::getenv("MATPOINT_MAX_PARTICLES"))
                if (const double v = std::strtod(env, nullptr); v > 0) cap = std::min(cap, v);
            if (expected_particles > cap)
                throw InputError(file + ": " + b.pointer_of("particles_per_cell") + ": about " +
                                 format_number(expected_particles) + " particles, more than the limit of " +
                                 format_number(cap) + " (raise dx or lower particles_per_cell)");
        }
        const std::vector<Vec<double, dim>> xs = sample_shape(shape, dx, ppc, sampling, std::uint64_t(seed));
        if (xs.empty())
            throw InputError(file + ": " + sp + ": body \"" + name +
                             "\" has no particles (shape too small for dx and particles_per_cell)");

        // Volumes are exact: V_p = shape volume / N, so body mass = density x volume.
        // (A winding-number solid whose holes could not be filled has no closed volume: then the
        // sampling density's estimate, N dx^dim / ppc.)
        double volume = shape.volume();
        if (!(volume > 0)) volume = double(xs.size()) * std::pow(dx, dim) / ppc;
        const double Vp = volume / double(xs.size());
        Vec<double, dim> centre = Vec<double, dim>::Zero();
        for (const auto& x : xs) centre += x;
        centre /= double(xs.size());

        // Hydrostatic start: J = 1 - rho g depth / kappa, depth below the body's top along gravity.
        double kappa = 0;
        Vec<double, dim> up = Vec<double, dim>::Zero();
        double top = 0;
        if (initial == "hydrostatic" && !material.projection()) {  // incompressible: J = 1 at any depth
            if (!std::holds_alternative<VolumetricFluid<T, dim>>(material.model))
                b.fail("initial_state", "\"hydrostatic\" needs a volumetric_fluid material, body \"" + name +
                                            "\" is " + material.model_name());
            kappa = double(std::get<VolumetricFluid<T, dim>>(material.model).kappa);
            if (gravity.norm() > 0) up = -gravity / gravity.norm();
            top = -1e300;
            for (int c = 0; c < (1 << dim); ++c) {  // highest point of the shape along up
                Vec<double, dim> corner;
                for (int a = 0; a < dim; ++a) corner[a] = (c >> a) & 1 ? shape.bounds_max()[a] : shape.bounds_min()[a];
                top = std::max(top, shape.type == ShapeType::box ? up.dot(corner) : up.dot(shape.center) + shape.radius);
            }
        }
        const int body = sim.add_body(name, mat);
        sim.particles().reserve(sim.particles().size() + xs.size());  // exact: no doubling growth
        for (const auto& x : xs) {
            Vec<double, dim> v = v0;
            const Vec<double, dim> r = x - centre;
            if constexpr (dim == 2) {
                v += omega[0] * Vec<double, 2>(-r[1], r[0]);
            } else {
                v += omega.cross(r);
            }
            double J = 1;
            if (kappa > 0) {
                J = 1 - double(material.density) * gravity.norm() * (top - up.dot(x)) / kappa;
                if (J <= 0.5)
                    throw InputError(file + ": " + b.pointer_of("initial_state") + ": body \"" + name +
                                     "\": hydrostatic compression J = " + format_number(J) +
                                     " is too large for bulk_modulus " + format_number(kappa));
            }
            const double V0 = Vp / J;  // reference volume at J = 1
            sim.particles().push_back(x.template cast<T>(), v.template cast<T>(), T(double(material.density) * V0),
                                      T(J), mat, body);
        }
    }
    // Projection fluids next to MPM bodies: one-way coupled (the bodies are moving walls).
    int projected = 0;
    for (const BodyInfo& b : sim.bodies()) projected += sim.materials()[std::size_t(b.material)].projection();
    if (projected < int(sim.bodies().size()) && solver.cfl > 1)
        throw InputError(file + ": " + cfl_pointer + ": must be at most 1 with MPM bodies, got " + format_number(solver.cfl));
    // ---- colliders ----------------------------------------------------------------------------
    if (root.has("colliders")) {
        std::vector<JsonReader> colliders = root.object_array("colliders");
        for (std::size_t ci = 0; ci < colliders.size(); ++ci) {
            JsonReader& c = colliders[ci];
            c.string_or("name", "collider" + std::to_string(ci));
            Shape<dim> shape = read_shape<dim>(c.object("shape"), file);
            absolute_mesh_path(resolved["colliders"][ci]["shape"], file);
            const std::string mode = c.choice("mode", {"sticky", "slip", "separate"}, "slip");
            const double friction = c.positive_or("friction", 0.0, true);
            const Vec<double, dim> v = read_vec_or<dim>(c, "velocity", Vec<double, dim>::Zero());
            const AngularVec<double, dim> omega = read_angular_velocity<dim>(c);
            c.finish();
            resolved["colliders"][ci]["mode"] = mode;
            resolved["colliders"][ci]["velocity"] = std::vector<double>(v.data(), v.data() + dim);
            resolved["colliders"][ci]["friction"] = friction;
            sim.add_collider(Collider<dim>(std::move(shape), boundary_mode(mode), friction, v, omega, dx));
        }
    } else {
        root.allow("colliders");
    }
    root.finish();
    sim.refresh_max_speed();
    out.info.resolved = resolved;
    return out;
}

}  // namespace

std::string material_search_dir() {
    if (const char* env = std::getenv("MATPOINT_MATERIAL_PATH"); env && *env) return env;
    return MATPOINT_MATERIAL_DIR;
}

void apply_overrides(json& scene, const std::vector<std::string>& overrides, const std::string& file) {
    for (const std::string& o : overrides) {
        const auto eq = o.find('=');
        if (eq == std::string::npos || o.empty() || o[0] != '/')
            throw InputError("--set " + o + ": expected /json/pointer=VALUE");
        const std::string ptr = o.substr(0, eq);
        const std::string text = o.substr(eq + 1);
        json value = json::parse(text, nullptr, false);
        if (value.is_discarded()) value = text;
        try {
            json::json_pointer p(ptr);
            // The parent must exist: a typo in the path is an error, not a new key.
            if (!p.parent_pointer().empty() && !scene.contains(p.parent_pointer()))
                throw InputError(file + ": --set " + o + ": " + p.parent_pointer().to_string() + " does not exist");
            scene[p] = value;
        } catch (const json::exception& e) {
            throw InputError(file + ": --set " + o + ": invalid JSON pointer " + ptr);
        }
    }
}

AnyScene load_scene_json(json scene, const std::string& file) {
    if (!scene.is_object()) throw InputError(file + ": /: expected an object");
    if (!scene.contains("dim")) throw InputError(file + ": /dim: missing required key (2 or 3)");
    const json& d = scene["dim"];
    // The scalar type is chosen before the scene is read (the reader then validates the key).
    bool single = false;
    if (scene.contains("solver") && scene["solver"].is_object() && scene["solver"].contains("precision"))
        single = scene["solver"]["precision"] == "float";
    if (d == 2) return single ? AnyScene(build<float, 2>(std::move(scene), file)) : AnyScene(build<double, 2>(std::move(scene), file));
    if (d == 3) return single ? AnyScene(build<float, 3>(std::move(scene), file)) : AnyScene(build<double, 3>(std::move(scene), file));
    throw InputError(file + ": /dim: expected 2 or 3, got " + d.dump());
}

AnyScene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
    json scene = read_json_file(path);
    apply_overrides(scene, overrides, path);
    return load_scene_json(std::move(scene), path);
}

}  // namespace matpoint
