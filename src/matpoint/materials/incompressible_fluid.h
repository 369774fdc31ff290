#pragma once
/// Incompressible Newtonian liquid. It is no constitutive model of MPM: its particles belong to the
/// projection solver (solvers/projection_solver.h), which carries their velocities (and APIC's
/// affine rows) to a staggered MAC grid, where gravity, implicit viscosity and a pressure
/// projection (div u = 0) act [Bridson 2015; Zhu & Bridson 2005; Jiang et al. 2015]. The pressure
/// is implicit, so the time step is bounded by the flow's CFL number only (no sound speed), and
/// nothing but the velocity field moves the particles (J stays as it is).
/// Parameters: `density` (on the material), `viscosity` mu [Pa s] (default 0).
#include "matpoint/core/json_reader.h"

namespace matpoint {

template <class T>
struct IncompressibleFluid {
    static constexpr const char* name = "incompressible_fluid";

    struct Params {
        double viscosity = 0;
    };
    static Params read(JsonReader& r) {
        Params p;
        p.viscosity = r.positive_or("viscosity", 0.0, true);
        return p;
    }

    T viscosity = T(0);  ///< dynamic viscosity mu [Pa s]
    IncompressibleFluid() = default;
    explicit IncompressibleFluid(const Params& p) : viscosity(T(p.viscosity)) {}
};

}  // namespace matpoint
