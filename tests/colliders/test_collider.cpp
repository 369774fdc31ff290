// Colliders: thin mesh plates do not leak, analytic obstacles keep particles out, moving
// obstacles drag what they touch, and the signed distances match the shapes.
#include <catch2/catch.hpp>

#include <filesystem>

#include "matpoint/scene/scene_loader.h"

using namespace matpoint;
namespace fs = std::filesystem;

TEST_CASE("colliders: the sampled mesh distance matches the analytic one, rigid motion moves it", "[colliders][3d]") {
    Shape<3> box;
    box.type = ShapeType::mesh;
    box.mesh = std::make_shared<const MeshSolid>(make_box_mesh(Vec<double, 3>(0, 0, 0), Vec<double, 3>(0.2, 0.1, 0.2)),
                                                 InsideMethod::side_of_mesh, MeshRepair::none, "box");
    const Collider<3> c(box, BoundaryMode::slip, 0, Vec<double, 3>(1, 0, 0), Vec<double, 3>(0, 0, 0), 0.01);
    Vec<double, 3> n;
    CHECK(c.phi(Vec<double, 3>(0.1, 0.13, 0.1), 0.0, &n) == Approx(0.03).margin(1e-6));
    CHECK((n - Vec<double, 3>(0, 1, 0)).norm() < 1e-6);
    CHECK(c.phi(Vec<double, 3>(0.1, 0.05, 0.1), 0.0) == Approx(-0.05).margin(1e-6));
    // After 0.5 s at 1 m/s along x, the same point relative to the box is 0.5 m further.
    CHECK(c.phi(Vec<double, 3>(0.6, 0.13, 0.1), 0.5) == Approx(0.03).margin(1e-6));
    CHECK(c.velocity_at(Vec<double, 3>(0, 0, 0), 0.2) == Vec<double, 3>(1, 0, 0));
}

TEST_CASE("colliders: water dropped on a plate mesh thinner than a cell does not leak", "[colliders][mesh][3d]") {
    // Plate 0.004 m thick (a fifth of dx), spanning the whole tank at y = 0.15 m.
    const fs::path plate = fs::temp_directory_path() / "matpoint_plate.obj";
    write_obj(make_box_mesh(Vec<double, 3>(-0.1, 0.148, -0.1), Vec<double, 3>(0.5, 0.152, 0.5)), plate.string(), "plate");
    for (const char* mode : {"slip", "separate"}) {
        nlohmann::json scene = {
            {"dim", 3},
            {"domain", {{"min", {0, 0, 0}}, {"max", {0.4, 0.4, 0.4}}}},
            {"dx", 0.02},
            {"gravity", {0, -9.81, 0}},
            {"end_time", 0.4},
            {"bodies",
             {{{"name", "water"},
               {"material", {{"model", "volumetric_fluid"}, {"density", 1000}, {"bulk_modulus", 1e5}}},
               {"velocity", {0, -1, 0}},
               {"shape", {{"type", "box"}, {"min", {0.1, 0.25, 0.1}}, {"max", {0.3, 0.35, 0.3}}}}}}},
            {"colliders", {{{"shape", {{"type", "mesh"}, {"path", plate.string()}}}, {"mode", mode}}}}};
        AnyScene any = load_scene_json(scene, "plate.json");
        auto& s = std::get<LoadedScene<3>>(any);
        s.sim->advance_to(0.4);
        std::size_t below = 0;
        double ymin = 1;
        for (const auto& x : s.sim->particles().x) {
            below += x[1] < 0.15;
            ymin = std::min(ymin, x[1]);
        }
        INFO("mode " << mode << ": lowest particle at y = " << ymin << " m");
        CHECK(below == 0);
        CHECK(ymin > 0.14);  // it landed on the plate (and spread), not stuck in the air
        CHECK(ymin < 0.17);
    }
}

TEST_CASE("colliders: a static disk keeps a falling jelly out, a moving paddle drags a block", "[colliders][2d]") {
    nlohmann::json scene = {
        {"dim", 2},
        {"domain", {{"min", {0, 0}}, {"max", {1, 1}}}},
        {"dx", 0.02},
        {"gravity", {0, -9.81}},
        {"end_time", 0.6},
        {"bodies",
         {{{"name", "jelly"},
           {"material", "jelly"},
           {"shape", {{"type", "sphere"}, {"center", {0.5, 0.75}}, {"radius", 0.1}}}}}},
        {"colliders", {{{"shape", {{"type", "sphere"}, {"center", {0.5, 0.35}}, {"radius", 0.15}}}, {"mode", "separate"}}}}};
    AnyScene any = load_scene_json(scene, "disk.json");
    auto& s = std::get<LoadedScene<2>>(any);
    s.sim->advance_to(0.6);
    double phi_min = 1;
    for (const auto& x : s.sim->particles().x) phi_min = std::min(phi_min, (x - Vec<double, 2>(0.5, 0.35)).norm() - 0.15);
    INFO("deepest particle " << -phi_min << " m inside the disk");
    CHECK(phi_min > -1e-9);

    nlohmann::json paddle = scene;
    paddle["gravity"] = {0, 0};
    paddle["bodies"][0]["shape"] = {{"type", "box"}, {"min", {0.3, 0.4}}, {"max", {0.5, 0.6}}};
    paddle["colliders"][0] = {{"shape", {{"type", "box"}, {"min", {0.1, 0.3}}, {"max", {0.25, 0.7}}}},
                              {"mode", "separate"},
                              {"velocity", {0.5, 0}}};
    AnyScene any2 = load_scene_json(paddle, "paddle.json");
    auto& s2 = std::get<LoadedScene<2>>(any2);
    s2.sim->advance_to(0.6);
    const auto t = s2.sim->totals();
    INFO("block velocity " << t.momentum[0] / t.mass);
    CHECK(t.momentum[0] / t.mass > 0.4);  // pushed at the paddle's 0.5 m/s (elastic rebound aside)
    // The energy check's budget: the paddle's work, sum m dv.v_paddle, paid for the block's kinetic
    // energy (and what the contact dissipated), starting from 0.
    INFO("paddle work " << s2.sim->energy_budget().collider_work << " J, kinetic energy " << t.kinetic_energy << " J");
    CHECK(s2.sim->energy_budget().collider_work >= t.kinetic_energy);
    CHECK(s2.sim->energy_budget().collider_work < 3 * t.kinetic_energy);
    for (const auto& x : s2.sim->particles().x) CHECK(x[0] >= 0.25 + 0.5 * 0.6 - 1e-9);
}
