#pragma once
/// Solver settings from the scene and the StepPlan built once from them: which stages and which
/// variants run. Nothing in a hot loop reads strings or flags beyond the plan.
#include <string>

#include "matpoint/core/types.h"
#include "matpoint/kernels/bspline.h"

namespace matpoint {

/// Particle/grid transfer [Jiang et al. 2015]: PIC, FLIP blended with PIC by flip_ratio, APIC.
enum class Transfer { pic, flip, apic };

/// Domain-wall condition on grid velocities: sticky v = 0; slip v.n = 0; separate v.n >= 0
/// (inward n); slip and separate apply Coulomb friction to the tangential part.
enum class BoundaryMode { sticky, slip, separate };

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
    Domain<T, dim> domain;
};

}  // namespace matpoint
