#pragma once
/// A scene as read from JSON (scene_loader.cpp: parse, validate), before anything is sampled, and
/// build() (scene_build.cpp), which samples its bodies and starts the Simulation.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "matpoint/core/settings.h"
#include "matpoint/geometry/shapes.h"
#include "matpoint/scene/scene_loader.h"

namespace matpoint {

/// One body as read: its material (an index into SceneSpec::materials), shape and start state.
template <int dim>
struct BodySpec {
    std::string name;
    int material = -1;
    Shape<dim> shape;
    double particles_per_cell = 0;
    Sampling sampling = Sampling::grid;
    int seed = 1;
    Vec<double, dim> velocity = Vec<double, dim>::Zero();
    AngularVec<double, dim> angular_velocity = AngularVec<double, dim>::Zero();
    bool hydrostatic = false;
    std::optional<bool> slip;  ///< `coupling.slip`: how a projection liquid flows along this MPM body
    bool fixed = false;        ///< `fixed`: held in place (BodyInfo::fixed)
    std::string shape_pointer, ppc_pointer, initial_pointer;  ///< for the messages of validate and build
};

template <int dim>
struct ColliderSpec {
    Shape<dim> shape;
    BoundaryMode mode = BoundaryMode::slip;
    double friction = 0;
    Vec<double, dim> velocity = Vec<double, dim>::Zero();
    AngularVec<double, dim> angular_velocity = AngularVec<double, dim>::Zero();
};

/// A scene read from JSON, before anything is sampled.
template <class T, int dim>
struct SceneSpec {
    SceneInfo info;  ///< info.file: the scene file, for every message
    Domain<double, dim> domain;
    double dx = 0;
    Vec<double, dim> gravity = Vec<double, dim>::Zero();
    SolverSettings solver;
    FluidSolver fluid = FluidSolver::mpm;  ///< `solver.fluid`: how volumetric_fluid materials run
    std::string cfl_pointer = "/solver/cfl";
    std::vector<Material<T, dim>> materials;  ///< in the order bodies first name them
    std::vector<BodySpec<dim>> bodies;
    std::vector<ColliderSpec<dim>> colliders;
    nlohmann::json resolved;  ///< the scene after --set, with defaults and materials filled in
};

/// Samples the bodies into particles, adds the colliders and starts the simulation.
template <class T, int dim>
LoadedScene<dim, T> build(const SceneSpec<T, dim>& spec);

}  // namespace matpoint
