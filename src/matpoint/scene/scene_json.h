#pragma once
/// The scene file's geometric values, read with their JSON paths in every message: vectors,
/// scale, shapes (box, sphere, mesh through assimp) and angular velocities. Used by the scene
/// loader only (scene_loader.cpp).
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/core/json_reader.h"
#include "matpoint/geometry/shapes.h"

namespace matpoint::scene_json {

namespace fs = std::filesystem;
using nlohmann::json;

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

inline std::string vec_text(const double* v, int n) {
    std::string s = "[";
    for (int a = 0; a < n; ++a) s += (a ? ", " : "") + format_number(v[a]);
    return s + "]";
}

/// `scale`: a number or a vector of 3.
inline Vec<double, 3> read_scale(JsonReader& r) {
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
inline void absolute_mesh_path(nlohmann::json& shape, const std::string& scene_file) {
    if (!shape.contains("path") || !shape["path"].is_string()) return;
    const fs::path rel = shape["path"].get<std::string>();
    shape["path"] = fs::absolute(rel.is_absolute() ? rel : fs::path(scene_file).parent_path() / rel).lexically_normal().string();
}

/// With solver.fluid = "projection", a volumetric_fluid material runs as an incompressible_fluid
/// of the same density and viscosity (its bulk modulus is not needed).
}  // namespace matpoint::scene_json
