#pragma once
/// The simulation state and its time stepping: one explicit MPM step as the data flow
/// particles -> P2G -> grid update -> G2P -> particle update, and the adaptive time step.
#include <algorithm>
#include <atomic>
#include <string>
#include <vector>

#include "matpoint/colliders/collider.h"
#include "matpoint/core/types.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid/sparse_grid.h"
#include "matpoint/materials/material.h"
#include "matpoint/particle_update/particle_checks.h"
#include "matpoint/particles/particle_set.h"
#include "matpoint/step/plan.h"

namespace matpoint {

struct BodyInfo {
    std::string name;
    int material = 0;
};

/// What advance_to() did.
struct StepSummary {
    long steps = 0;
    double dt_min = 0, dt_max = 0;
};

/// Seconds spent per stage since construction (or reset), summed over steps.
struct StageTimes {
    double sort = 0;    ///< grid rebuild: particle keys, sort, block activation
    double p2g = 0;     ///< including the stress of each particle
    double grid = 0;    ///< grid update
    double g2p = 0;
    double particles = 0;  ///< particle update
    double total() const { return sort + p2g + grid + g2p + particles; }
};

/// What the projection-fluid solves did: the last step, and the worst step since the last
/// reset (the stats.csv row of a frame).
struct ProjectionStats {
    int pressure_iterations = 0;
    double pressure_residual = 0;  ///< relative divergence max |div u| dx / max |u| after the solve
    int viscosity_iterations = 0;
    void merge(const ProjectionStats& s) {
        pressure_iterations = std::max(pressure_iterations, s.pressure_iterations);
        pressure_residual = std::max(pressure_residual, s.pressure_residual);
        viscosity_iterations = std::max(viscosity_iterations, s.viscosity_iterations);
    }
};

/// The energy check [J]. Explicit MPM with PIC/FLIP/APIC transfers and the projection fluid never
/// create energy, and elastic energy is >= 0, so the kinetic plus gravitational energy of the
/// particles, E = sum 1/2 m |v|^2 - sum m g.x, stays below the energy at the start (kinetic,
/// gravitational and elastic, sum V0 psi) plus the work moving colliders did since. A step whose
/// E exceeds that bound by more than `allowance` (a quarter of the largest kinetic energy seen,
/// plus M |g| dx for position corrections and clamping) is a blow-up. Off where the sums are no
/// bound: one-way coupled fluid and MPM bodies, and projection fluids with moving colliders.
struct EnergyBudget {
    bool active = false;
    double initial = 0, collider_work = 0, max_kinetic = 0, slack = 0;
    double bound() const { return initial + collider_work; }
    double allowance() const { return 0.25 * max_kinetic + slack; }
};

/// Everything the future of a run depends on (a checkpoint): the particles in storage order, the
/// clock, the step controller (max |v_p|, dt scale) and the energy check. The grids are rebuilt
/// from the particles every step, and the step draws no random numbers.
template <class T, int dim>
struct SimulationState {
    ParticleSet<T, dim> particles;
    T time = T(0);
    long step = 0;
    T max_speed = T(0);
    T dt_scale = T(1);
    EnergyBudget energy;
};

/// Particle totals: mass [kg], momentum [kg m/s], kinetic energy [J], angular momentum about the
/// origin [kg m^2/s], including APIC's particle spin m_p D axial(C_p) [Jiang et al. 2015, sec. 5.3].
template <class T, int dim>
struct Totals {
    double mass = 0;
    Vec<double, dim> momentum = Vec<double, dim>::Zero();
    double kinetic_energy = 0;
    AngularVec<double, dim> angular_momentum = AngularVec<double, dim>::Zero();
};

/// Bytes held per particle: the attributes (F only where some material uses it, C or only its
/// trace: particle_set.h) and the sort (block key, permutation, visited flag).
template <class T, int dim>
constexpr std::size_t particle_bytes_per_particle(bool store_F = true, bool store_C = true) {
    return 2 * sizeof(Vec<T, dim>) + 2 * sizeof(T) + (store_F ? sizeof(Mat<T, dim>) : 0) +
           (store_C ? sizeof(Mat<T, dim>) : sizeof(T)) + 2 * sizeof(std::int32_t) + sizeof(std::int64_t) +
           sizeof(std::uint64_t) + sizeof(std::uint32_t) + sizeof(std::uint8_t);
}
/// Bytes per active grid node: mass, velocity, old velocity.
template <class T, int dim>
constexpr std::size_t grid_bytes_per_node() {
    return sizeof(T) + 2 * sizeof(Vec<T, dim>);
}

template <class T, int dim>
class Simulation {
public:
    static constexpr int dimension = dim;
    using scalar = T;
    Simulation(const Domain<T, dim>& domain, T dx, const Vec<T, dim>& gravity, const SolverSettings& solver);

    // ---- set-up -------------------------------------------------------------------------------
    int add_material(const Material<T, dim>& m);
    int add_body(const std::string& name, int material);
    void add_collider(Collider<dim> c) { m_colliders.push_back(std::move(c)); }
    ParticleSet<T, dim>& particles() { return m_particles; }

    // ---- stepping -----------------------------------------------------------------------------
    /// dt = min(cfl dx / max|v_p|, each material's stable dt, dt_max) or the fixed `solver.dt`,
    /// times dt_scale (1 unless a retry after a blow-up halved it), cut to land on t_end.
    T next_dt(T t_end) const;
    void set_dt_scale(T s) { m_dt_scale = s; }
    T dt_scale() const { return m_dt_scale; }
    /// One explicit MPM step of size dt. Throws SimulationError when a particle fails a check.
    void advance_one_step(T dt);
    /// Steps until time() == t_end, or until *stop becomes true (checked after each step).
    StepSummary advance_to(T t_end, const std::atomic<bool>* stop = nullptr);

    // ---- state --------------------------------------------------------------------------------
    const ParticleSet<T, dim>& particles() const { return m_particles; }
    const std::vector<Material<T, dim>>& materials() const { return m_materials; }
    const std::vector<BodyInfo>& bodies() const { return m_bodies; }
    const std::vector<Collider<dim>>& colliders() const { return m_colliders; }
    const SparseGrid<T, dim>& grid() const { return m_grid; }
    SparseGrid<T, dim>& grid() { return m_grid; }
    const StepPlan<T, dim>& plan() const { return m_plan; }
    const SolverSettings& solver() const { return m_solver; }
    const Domain<T, dim>& domain() const { return m_plan.domain; }
    T dx() const { return m_dx; }
    T time() const { return m_time; }
    long step_index() const { return m_step; }
    Totals<T, dim> totals() const;
    const StageTimes& stage_times() const { return m_times; }
    void reset_stage_times() { m_times = StageTimes{}; }
    /// Whether particles store F (some material uses it); decided before the first step.
    bool stores_F() const;
    /// Whether particles store the velocity gradient C (APIC, F's update or a viscous MPM fluid
    /// needs it) or only its trace; decided before the first step.
    bool stores_C() const;
    /// Recomputes max |v_p| (after particles were changed from outside the step).
    void refresh_max_speed();
    /// The state to roll back to (retry after a blow-up) or to checkpoint, and back.
    SimulationState<T, dim> state();
    void restore(const SimulationState<T, dim>& s);
    const EnergyBudget& energy_budget() const { return m_energy; }

    /// Stages on their own (also for tests): (1) P2G on a grid rebuilt around the particles,
    /// (3) G2P from the current grid.
    void transfer_to_grid(T dt);
    void transfer_to_particles();

    // ---- projection fluids ----------------------------------------------------------------
    /// Whether the step runs on the MAC grid (every body an incompressible_fluid).
    bool projection() const {
        if (m_prepared) return m_plan.projection;
        for (const BodyInfo& b : m_bodies)
            if (m_materials[std::size_t(b.material)].projection()) return true;
        return false;
    }
    const MacGrid<T, dim>& mac() const { return m_mac; }
    /// The stages one step runs, in order, with their variants (the plan, which it builds first when
    /// no step has run): what `matpoint run` and `validate` report, e.g. "MPM (quadratic, APIC): sort
    /// by block, P2G with stress, grid update (gravity, slip walls), G2P, particle update (F, J)".
    std::string stages();
    /// Grid blocks (MPM) and MAC cells (projection) of the last step.
    std::size_t active_blocks() const { return m_grid.block_count(); }
    std::size_t active_cells() const { return m_mac.size(); }
    const ProjectionStats& last_projection() const { return m_projection_last; }
    /// Worst solve since the last call (then reset).
    ProjectionStats take_projection_stats() {
        const ProjectionStats s = m_projection_worst;
        m_projection_worst = {};
        return s;
    }
    /// Fluid volume [m^dim] of the particles now: per cell the liquid share from its density
    /// (grid_update/mac_update.h).
    double fluid_volume() const;

private:
    /// Per material, whether it is a projection fluid; the positions of those particles.
    std::vector<char> projection_mask() const;
    std::vector<Vec<T, dim>> fluid_positions(const std::vector<char>& fluid) const;
    /// The fluid's part of a step (P2G to the MAC grid .. advection) without advancing time;
    /// returns the checks of the fluid particles' new state.
    ParticleCheck project_fluid(T dt);
    /// Wall faces next to MPM-solid cells take the MPM grid's velocity (one-way coupling).
    void set_mpm_wall_velocities(const std::vector<char>& mpm_solid);
    /// (2) Grid update: velocities, gravity, walls, colliders; returns the colliders' work [J].
    double update_grid(T dt);
    /// Throws SimulationError for the step just taken when a particle failed a check or the
    /// energy exceeds its budget.
    void check_step(const ParticleCheck& c);
    [[noreturn]] void fail_step(std::int64_t index, const std::string& what) const;
    /// Storage index of the particle with the largest |v| (a NaN counts as largest).
    std::int64_t fastest_particle() const;
    void start_energy_budget();

    T m_dx;
    SolverSettings m_solver;
    StepPlan<T, dim> m_plan;
    ParticleSet<T, dim> m_particles;
    std::vector<Material<T, dim>> m_materials;
    std::vector<BodyInfo> m_bodies;
    std::vector<Collider<dim>> m_colliders;
    SparseGrid<T, dim> m_grid;
    MacGrid<T, dim> m_mac;
    T m_fluid_density = T(1000), m_fluid_viscosity = T(0);
    ProjectionStats m_projection_last, m_projection_worst;
    StageTimes m_times;
    bool m_prepared = false;
    /// Once, before the first transfer: drop F when no material uses it; choose MPM or the
    /// projection path.
    void prepare();
    T m_time = T(0);
    long m_step = 0;
    T m_max_speed = T(0);
    T m_dt_scale = T(1);
    T m_material_dt = T(0);  ///< min over materials of their stable dt
    EnergyBudget m_energy;
};

}  // namespace matpoint
