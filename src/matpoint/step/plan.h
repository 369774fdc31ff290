#pragma once
/// Solver settings from the scene and the StepPlan built once from them: which stages and which
/// variants run. Nothing in a hot loop reads strings or flags beyond the plan.
#include <string>
#include <vector>

#include "matpoint/core/types.h"
#include "matpoint/kernels/bspline.h"

namespace matpoint {

/// Particle/grid transfer [Jiang et al. 2015]: PIC, FLIP blended with PIC by flip_ratio, APIC.
enum class Transfer { pic, flip, apic };

/// Domain-wall condition on grid velocities: sticky v = 0; slip v.n = 0; separate v.n >= 0
/// (inward n); slip and separate apply Coulomb friction to the tangential part.
enum class BoundaryMode { sticky, slip, separate };

/// How projection-fluid particles move through the grid velocity.
enum class Advection { euler, rk2, rk4 };

inline const char* to_string(Advection a) { return a == Advection::euler ? "euler" : a == Advection::rk2 ? "rk2" : "rk4"; }
inline const char* to_string(Transfer t) { return t == Transfer::pic ? "pic" : t == Transfer::flip ? "flip" : "apic"; }
inline const char* to_string(BoundaryMode b) {
    return b == BoundaryMode::sticky ? "sticky" : b == BoundaryMode::slip ? "slip" : "separate";
}

struct SolverSettings {
    Transfer transfer = Transfer::apic;
    double flip_ratio = 0.95;
    KernelType kernel = KernelType::quadratic;
    double cfl = 0.4;
    double dt_max = 1e-3;
    double fixed_dt = 0;  ///< > 0: `solver.dt`, forces this step
    // Projection fluids (incompressible_fluid):
    Advection advection = Advection::rk2;
    double pressure_tolerance = 1e-6;  ///< relative divergence max |div u| dx / max |u|
    int pressure_max_iterations = 2000;
    /// Volume correction strength beta: cells denser than rest get the divergence target
    /// beta (rho / rho0 - 1) / dt (0: off).
    double volume_correction = 0.5;
    /// Free surface p = 0 at the sub-cell surface position (ghost fluid), or at the air cell centre.
    bool ghost_fluid = true;
};

template <class T, int dim>
struct Domain {
    Vec<T, dim> min = Vec<T, dim>::Zero();
    Vec<T, dim> max = Vec<T, dim>::Ones();
    BoundaryMode boundary = BoundaryMode::slip;
    T friction = T(0);
};

/// What one step does, decided once from the scene.
template <class T, int dim>
struct StepPlan {
    KernelType kernel = KernelType::quadratic;
    Transfer transfer = Transfer::apic;
    T flip_ratio = T(0.95);
    Vec<T, dim> gravity = Vec<T, dim>::Zero();
    bool apply_gravity = false;
    bool keep_old_velocity = false;  ///< FLIP needs the grid velocity before forces
    /// Every body is an incompressible_fluid: the step runs on the MAC grid (P2G to faces,
    /// gravity, viscosity, pressure projection, G2P, advection) instead of MPM.
    bool projection = false;
    bool viscosity = false;  ///< some projection fluid has viscosity > 0: the implicit solve runs
    /// Projection fluids and MPM bodies in one scene: MPM runs first, its bodies are moving solid
    /// boundaries of the fluid (one-way coupling).
    bool mixed = false;
    /// Per material, whether it is a projection fluid (only filled for mixed scenes): each path
    /// skips the other's particles.
    std::vector<char> projection_material;
    Domain<T, dim> domain;
};

}  // namespace matpoint
