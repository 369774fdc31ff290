#pragma once
/// Incompressible Newtonian liquid, run by the hybrid particle/grid method instead of MPM: the
/// particles carry velocity (and APIC's affine rows) to a staggered MAC grid, where gravity,
/// implicit viscosity and a pressure projection (div u = 0) act [Bridson 2015; Zhu & Bridson 2005;
/// Jiang et al. 2015]. No stress is computed on the particles: psi = 0, P = 0, tau = 0, and the
/// time step is bounded by the flow's CFL number only (no sound speed).
/// Parameters: `density` (on the material), `viscosity` mu [Pa s] (default 0).
#include "matpoint/core/json_reader.h"
#include "matpoint/core/types.h"

namespace matpoint {

template <class T, int dim>
struct IncompressibleFluid {
    static constexpr const char* name = "incompressible_fluid";
    static constexpr bool uses_F = false;
    static constexpr bool requires_positive_J = false;
    /// Solved by pressure projection on the MAC grid, not by MPM (step/simulation_impl.h).
    static constexpr bool projection = true;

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

    T psi(const Mat<T, dim>&) const { return T(0); }
    Mat<T, dim> first_piola(const Mat<T, dim>&) const { return Mat<T, dim>::Zero(); }
    Mat<T, dim> kirchhoff(const Mat<T, dim>&, T, const Mat<T, dim>&) const { return Mat<T, dim>::Zero(); }
    T small_strain_lambda() const { return T(0); }
    T small_strain_mu() const { return T(0); }
    /// No acoustic limit: the pressure is implicit.
    T wave_speed(T) const { return T(0); }
    /// No explicit viscous limit: viscosity is implicit (backward Euler).
    T kinematic_viscosity(T) const { return T(0); }
};

/// Whether a model is solved by the pressure projection.
template <class Model>
constexpr bool is_projection_model() {
    if constexpr (requires { Model::projection; })
        return Model::projection;
    else
        return false;
}

}  // namespace matpoint
