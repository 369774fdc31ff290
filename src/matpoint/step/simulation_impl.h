#pragma once
/// The definitions of Simulation<T, dim>'s members. Included only by the explicit instantiations,
/// which CMakeLists.txt generates (MATPOINT_INSTANCES: one translation unit per scalar type and
/// dimension, so that a parallel build compiles them at once).
#include "matpoint/step/simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/g2p/grid_to_particles.h"
#include "matpoint/g2p/mac_to_particles.h"
#include "matpoint/grid_update/grid_update.h"
#include "matpoint/grid_update/mac_update.h"
#include "matpoint/grid_update/pressure_projection.h"
#include "matpoint/grid_update/viscosity.h"
#include "matpoint/p2g/particles_to_grid.h"
#include "matpoint/p2g/particles_to_mac.h"
#include "matpoint/particle_update/advect_particles.h"
#include "matpoint/particle_update/update_particles.h"

namespace matpoint {

namespace detail {
/// Adds the seconds since construction to `into` on destruction.
struct StageTimer {
    double& into;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    explicit StageTimer(double& s) : into(s) {}
    ~StageTimer() { into += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};
}  // namespace detail
using detail::StageTimer;

template <class T, int dim>
Simulation<T, dim>::Simulation(const Domain<T, dim>& domain, T dx, const Vec<T, dim>& gravity,
                               const SolverSettings& solver)
    : m_dx(dx), m_solver(solver), m_grid(domain.min, dx), m_mac(domain.min, domain.max, dx) {
    m_plan.kernel = solver.kernel;
    m_plan.transfer = solver.transfer;
    m_plan.flip_ratio = T(solver.flip_ratio);
    m_plan.gravity = gravity;
    m_plan.apply_gravity = gravity.squaredNorm() > T(0);
    m_plan.keep_old_velocity = solver.transfer == Transfer::flip;
    m_plan.domain = domain;
    m_material_dt = std::numeric_limits<T>::infinity();
}

template <class T, int dim>
int Simulation<T, dim>::add_material(const Material<T, dim>& m) {
    m_materials.push_back(m);
    m_material_dt = std::min(m_material_dt, m.stable_dt(m_dx, T(m_solver.cfl)));
    return int(m_materials.size()) - 1;
}

template <class T, int dim>
int Simulation<T, dim>::add_body(const std::string& name, int material) {
    m_bodies.push_back({name, material});
    return int(m_bodies.size()) - 1;
}

template <class T, int dim>
T Simulation<T, dim>::next_dt(T t_end) const {
    const T remaining = t_end - m_time;
    T dt;
    if (m_solver.fixed_dt > 0) {
        dt = T(m_solver.fixed_dt);
    } else {
        dt = std::min(T(m_solver.dt_max), m_material_dt);
        if (m_max_speed > T(0)) dt = std::min(dt, T(m_solver.cfl) * m_dx / m_max_speed);
    }
    dt *= m_dt_scale;
    // Land exactly on t_end in equal steps: no sliver step before a frame.
    if (remaining <= dt * T(1 + 1e-6)) return remaining;
    if (m_solver.fixed_dt > 0) return dt;
    const T steps = std::ceil(remaining / dt);
    return remaining / steps;
}

template <class T, int dim>
void Simulation<T, dim>::advance_one_step(T dt) {
    if (!m_prepared) prepare();
    ParticleCheck check;
    if (m_plan.projection && !m_plan.mixed) {
        check = project_fluid(dt);  // every body is a projection fluid
    } else {
        transfer_to_grid(dt);                    // (1) P2G
        const double work = update_grid(dt);     // (2) grid update
        ParticleCheck fluid;
        // Mixed scenes: the fluid's step, with the MPM bodies as moving walls at their new velocity.
        if (m_plan.mixed) fluid = project_fluid(dt);
        transfer_to_particles();  // (3) G2P
        StageTimer timer(m_times.particles);  // (4) particle update
        check = update_particles(m_particles, m_materials, m_grid, m_plan, m_colliders, double(m_time), dt);
        check.collider_work += work;
        if (m_plan.mixed) {
            if (check.failed < 0) check.failed = fluid.failed, check.what = fluid.what;
            check.kinetic += fluid.kinetic, check.potential += fluid.potential;
            check.collider_work += fluid.collider_work;
            check.max_speed = std::max(check.max_speed, fluid.max_speed);
        }
    }
    m_max_speed = T(check.max_speed);
    m_time += dt;
    ++m_step;
    check_step(check);
}

template <class T, int dim>
std::string Simulation<T, dim>::stages() {
    if (!m_prepared) prepare();
    const StepPlan<T, dim>& p = m_plan;
    const char* kernel = p.kernel == KernelType::linear ? "linear" : p.kernel == KernelType::cubic ? "cubic" : "quadratic";
    std::string transfer = p.transfer == Transfer::pic ? "PIC" : p.transfer == Transfer::apic ? "APIC" : "FLIP";
    if (p.transfer == Transfer::flip) transfer += " " + format_number(double(p.flip_ratio));
    std::string walls = std::string(to_string(p.domain.boundary)) + " walls";
    if (!m_colliders.empty()) walls += ", " + std::to_string(m_colliders.size()) + " collider" + (m_colliders.size() > 1 ? "s" : "");
    const std::string gravity = p.apply_gravity ? "gravity, " : "";
    std::string mpm = "MPM (" + std::string(kernel) + ", " + transfer + "): sort by block, P2G with stress, grid update (" +
                      gravity + walls + "), G2P, particle update (" + (stores_F() ? "F, J" : "J only") + ")";
    std::string projection = "projection (" + std::string(kernel) + ", " + transfer + "): MAC cells near the fluid, P2G to faces, " +
                             gravity + (p.viscosity ? "implicit viscosity, " : "") + "pressure projection (" +
                             (m_solver.ghost_fluid ? "ghost-fluid free surface" : "p = 0 at air cells") + ", " + walls +
                             ")" + (m_solver.volume_correction > 0 ? ", volume correction" : "") + ", G2P, advection " +
                             to_string(m_solver.advection);
    if (p.projection && !p.mixed) return projection;
    if (p.mixed) return mpm + "; then " + projection + " with the MPM bodies as moving walls";
    return mpm;
}

template <class T, int dim>
void Simulation<T, dim>::check_step(const ParticleCheck& c) {
    if (c.failed >= 0) fail_step(c.failed, c.what);
    if (!m_energy.active) return;
    m_energy.collider_work += c.collider_work;
    const double E = c.kinetic + c.potential;
    if (!(E <= m_energy.bound() + m_energy.allowance()))
        fail_step(fastest_particle(), "energy grew without a source: kinetic + gravitational " + format_number(E) +
                                 " J against at most " + format_number(m_energy.bound()) + " J (start + collider work) + " +
                                 format_number(m_energy.allowance()) + " J allowance; this is the fastest particle, |v| = " +
                                 format_number(c.max_speed) + " m/s");
    m_energy.max_kinetic = std::max(m_energy.max_kinetic, c.kinetic);
}

template <class T, int dim>
std::int64_t Simulation<T, dim>::fastest_particle() const {
    std::int64_t k = -1;
    T v2 = T(-1);
    for (std::size_t i = 0; i < m_particles.size(); ++i)
        if (!(m_particles.v[i].squaredNorm() <= v2)) v2 = m_particles.v[i].squaredNorm(), k = std::int64_t(i);
    return k;
}

template <class T, int dim>
void Simulation<T, dim>::fail_step(std::int64_t index, const std::string& what) const {
    std::string where = "step " + std::to_string(m_step) + ", t=" + format_number(double(m_time)) + " s";
    if (index >= 0) {
        const std::size_t i = std::size_t(index);
        const BodyInfo& b = m_bodies[std::size_t(m_particles.body[i])];
        where += ", particle " + std::to_string(m_particles.id[i]) + " (body \"" + b.name + "\", " +
                 m_materials[std::size_t(m_particles.material[i])].model_name() + ")";
    }
    throw SimulationError(where + ": " + what);
}

template <class T, int dim>
void Simulation<T, dim>::start_energy_budget() {
    bool moving_colliders = false;
    for (const Collider<dim>& c : m_colliders) moving_colliders = moving_colliders || c.moving();
    m_energy = EnergyBudget{};
    m_energy.active = !m_plan.mixed && !(m_plan.projection && moving_colliders);
    const auto& p = m_particles;
    double mass = 0, kinetic = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const Material<T, dim>& mat = m_materials[std::size_t(p.material[i])];
        const double m = double(p.m[i]);
        mass += m;
        kinetic += 0.5 * m * double(p.v[i].squaredNorm());
        m_energy.initial -= m * double(m_plan.gravity.dot(p.x[i]));
        const double V0 = m / double(mat.density);
        std::visit(
            [&](const auto& model) {
                using Model = std::decay_t<decltype(model)>;
                if constexpr (Model::uses_F) {
                    m_energy.initial += V0 * double(model.psi(p.F[i]));
                } else {
                    // J-only models: any F with det F = J has their psi.
                    const Mat<T, dim> F = Mat<T, dim>::Identity() * T(std::pow(double(p.J[i]), 1.0 / dim));
                    m_energy.initial += V0 * double(model.psi(F));
                }
            },
            mat.model);
    }
    m_energy.initial += kinetic;
    m_energy.max_kinetic = kinetic;
    m_energy.slack = mass * double(m_plan.gravity.norm()) * double(m_dx) + 1e-12 * std::abs(m_energy.initial);
}

template <class T, int dim>
SimulationState<T, dim> Simulation<T, dim>::state() {
    if (!m_prepared) prepare();
    return {m_particles, m_time, m_step, m_max_speed, m_dt_scale, m_energy};
}

template <class T, int dim>
void Simulation<T, dim>::restore(const SimulationState<T, dim>& s) {
    if (!m_prepared) prepare();
    m_particles = s.particles;
    m_time = s.time;
    m_step = s.step;
    m_max_speed = s.max_speed;
    m_dt_scale = s.dt_scale;
    m_energy = s.energy;
}

template <class T, int dim>
StepSummary Simulation<T, dim>::advance_to(T t_end, const std::atomic<bool>* stop) {
    StepSummary s;
    s.dt_min = std::numeric_limits<double>::infinity();
    while (m_time < t_end && !(stop && stop->load())) {
        const T dt = next_dt(t_end);
        if (!(dt > T(0))) break;
        advance_one_step(dt);
        ++s.steps;
        s.dt_min = std::min(s.dt_min, double(dt));
        s.dt_max = std::max(s.dt_max, double(dt));
    }
    if (s.steps == 0) s.dt_min = 0;
    return s;
}

template <class T, int dim>
void Simulation<T, dim>::refresh_max_speed() {
    T v2 = T(0);
    for (const auto& v : m_particles.v) v2 = std::max(v2, v.squaredNorm());
    m_max_speed = std::sqrt(v2);
}

template <class T, int dim>
bool Simulation<T, dim>::stores_F() const {
    for (const auto& m : m_materials)
        if (m.uses_F()) return true;
    return false;
}

template <class T, int dim>
bool Simulation<T, dim>::stores_C() const {
    if (m_plan.transfer == Transfer::apic || stores_F()) return true;
    for (const auto& m : m_materials)
        if (!m.projection() && m.dynamic_viscosity() > T(0)) return true;  // the viscous stress reads C
    return false;
}

template <class T, int dim>
void Simulation<T, dim>::prepare() {
    m_prepared = true;
    int projection_materials = 0, used = 0;
    std::vector<char> in_use(m_materials.size(), 0);
    for (const BodyInfo& b : m_bodies) in_use[std::size_t(b.material)] = 1;
    for (std::size_t k = 0; k < m_materials.size(); ++k) {
        if (!in_use[k]) continue;
        ++used;
        const Material<T, dim>& m = m_materials[k];
        if (!m.projection()) continue;
        if (projection_materials > 0 && m.density != m_fluid_density)
            throw SimulationError("projection fluids of different densities in one scene are not supported (\"" +
                                  m.name + "\": " + format_number(double(m.density)) + " kg/m^3)");
        m_fluid_density = m.density;
        m_fluid_viscosity = std::max(m_fluid_viscosity, m.dynamic_viscosity());
        ++projection_materials;
    }
    m_plan.projection = projection_materials > 0;
    m_plan.mixed = projection_materials > 0 && projection_materials < used;
    if (m_plan.mixed) m_plan.projection_material = projection_mask();
    m_plan.viscosity = m_fluid_viscosity > T(0);
    if (!stores_F()) {
        m_particles.F.clear();
        m_particles.F.shrink_to_fit();
    }
    if (!stores_C()) m_particles.drop_C();
    start_energy_budget();
}

template <class T, int dim>
void Simulation<T, dim>::transfer_to_grid(T dt) {
    if (!m_prepared) prepare();
    dispatch_kernel(m_plan.kernel, [&](auto kernel) {
        using Kernel = decltype(kernel);
        {
            StageTimer timer(m_times.sort);
            m_grid.rebuild(m_particles, kernel, m_plan.keep_old_velocity);  // sparse: only where matter is
        }
        StageTimer timer(m_times.p2g);
        particles_to_grid<Kernel>(m_particles, m_materials, m_plan, dt, m_grid);
    });
}

template <class T, int dim>
double Simulation<T, dim>::update_grid(T dt) {
    StageTimer timer(m_times.grid);
    apply_grid_forces(m_grid, m_plan, dt);
    apply_boundary_conditions(m_grid, m_plan);
    return m_colliders.empty() ? 0.0 : apply_collider_conditions(m_grid, m_colliders, double(m_time + dt));
}

template <class T, int dim>
void Simulation<T, dim>::transfer_to_particles() {
    StageTimer timer(m_times.g2p);
    dispatch_kernel(m_plan.kernel, [&](auto kernel) {
        grid_to_particles<decltype(kernel)>(m_grid, m_plan, m_particles);
    });
}

template <class T, int dim>
ParticleCheck Simulation<T, dim>::project_fluid(T dt) {
    auto& p = m_particles;
    const std::vector<char>& fluid = m_plan.projection_material;  // empty: every particle
    const double t = double(m_time);
    ProjectionStats stats;
    ParticleCheck check;
    std::array<std::vector<T>, dim> correction;  // advection-only velocity of the volume correction
    std::vector<char> mpm_solid;                  // per MAC cell: solid because an MPM body is in it
    dispatch_kernel(m_plan.kernel, [&](auto kernel) {
        using Kernel = decltype(kernel);
        {
            StageTimer timer(m_times.sort);
            if (fluid.empty())  // sparse: only cells near the fluid
                m_mac.rebuild(p.x, Kernel::support);
            else
                m_mac.rebuild(fluid_positions(fluid), Kernel::support);
            label_cells(m_mac, m_colliders, t + double(dt));
            if (!fluid.empty()) {
                // Cells holding an MPM particle are solid, moving with the MPM grid velocity.
                mpm_solid.assign(m_mac.size(), 0);
                for (std::size_t i = 0; i < p.size(); ++i) {
                    if (fluid[std::size_t(p.material[i])]) continue;
                    const std::int32_t c = m_mac.find(m_mac.cell_of(p.x[i]));
                    if (c >= 0) m_mac.label[std::size_t(c)] = CellLabel::solid, mpm_solid[std::size_t(c)] = 1;
                }
                m_mac.classify_faces();
            }
        }
        {
            StageTimer timer(m_times.p2g);  // (1)
            particles_to_mac<Kernel>(p, m_plan, m_mac);
        }
        {
            StageTimer timer(m_times.grid);  // (2)
            std::array<std::vector<std::uint8_t>, dim> known;
            auto mark_known = [&](bool need_weight) {
                for (int a = 0; a < dim; ++a) {
                    known[a].assign(m_mac.size(), 0);
                    for (std::size_t i = 0; i < m_mac.size(); ++i) {
                        const FaceKind k = m_mac.kind[a][i];
                        known[a][i] = k == FaceKind::wall || (k == FaceKind::fluid && (!need_weight || m_mac.weight[a][i] > T(0)));
                    }
                }
            };
            set_wall_velocities(m_mac, m_colliders, t + double(dt));
            if (!mpm_solid.empty()) set_mpm_wall_velocities(mpm_solid);
            mark_known(true);
            extrapolate_velocities(m_mac, known, Kernel::support + 1);
            if (m_plan.transfer == Transfer::flip) m_mac.u_old = m_mac.u;
            if (m_plan.apply_gravity) apply_mac_gravity(m_mac, m_plan.gravity, dt);
            if (m_plan.viscosity) {
                const SolveReport v = apply_viscosity(m_mac, m_fluid_viscosity / m_fluid_density, dt,
                                                      m_plan.domain.boundary == BoundaryMode::sticky,
                                                      m_solver.pressure_tolerance);
                stats.viscosity_iterations = v.iterations;
            }
            std::vector<T> surface, rho;
            if (m_solver.volume_correction > 0 || m_solver.ghost_fluid) rho = cell_densities(m_mac, p, fluid);
            if (m_solver.ghost_fluid) {
                surface = surface_distances(m_mac, rho, m_fluid_density);
                demote_surface_cells(m_mac, surface);
            }
            const PoissonSystem poisson = poisson_system(m_mac, surface);  // for both solves
            const SolveReport r = project_pressure(m_mac, poisson, m_fluid_density, dt, m_solver.pressure_tolerance,
                                                   m_solver.pressure_max_iterations, surface);
            stats.pressure_iterations = r.iterations;
            stats.pressure_residual = r.residual;
            if (m_solver.volume_correction > 0) {
                // Cells denser than rest spread by beta (rho / rho0 - 1) per step, in positions only.
                std::vector<T> source(m_mac.size(), T(0));
                const T beta = T(m_solver.volume_correction);
                bool any = false;
                for (std::size_t i = 0; i < m_mac.size(); ++i) {
                    if (m_mac.label[i] != CellLabel::fluid) continue;
                    // Interior cells (fluid or domain walls all around: the density is
                    // wall-corrected there) both ways, so that particles drifted apart close up
                    // again; cells near the surface, a collider or an MPM body, whose density reads
                    // low by nature, only when crowded.
                    bool interior = true;
                    for (int a = 0; a < dim && interior; ++a)
                        for (int side = 0; side < 2; ++side) {
                            const std::int32_t j = m_mac.neighbour(i, a, side);
                            if (j < 0) {
                                interior = false;
                                break;
                            }
                            const CellLabel l = m_mac.label[std::size_t(j)];
                            if (l == CellLabel::air ||
                                (l == CellLabel::solid && m_mac.in_domain(m_mac.coords(std::size_t(j)))))
                                interior = false;
                        }
                    const T excess = rho[i] / m_fluid_density - T(1);
                    if (excess > T(0) || interior) {
                        source[i] = beta * excess / dt;
                        any = any || excess != T(0);
                    }
                }
                if (any)
                    correction = volume_correction_velocity(m_mac, poisson, source, 1e-3, m_solver.pressure_max_iterations,
                                                            surface);
            }
            mark_known(false);
            extrapolate_velocities(m_mac, known, Kernel::support + 1);
        }
        {
            StageTimer timer(m_times.g2p);  // (3)
            mac_to_particles<Kernel>(m_mac, m_plan, p);
        }
        StageTimer timer(m_times.particles);  // (4)
        if (correction[0].empty()) {
            check = advect_particles(p, m_materials, m_mac, m_mac.u, m_plan, m_colliders, m_solver.advection,
                                     t, dt, fluid);
        } else {
            for (int a = 0; a < dim; ++a)
                for (std::size_t i = 0; i < m_mac.size(); ++i) correction[a][i] += m_mac.u[a][i];
            check = advect_particles(p, m_materials, m_mac, correction, m_plan, m_colliders,
                                     m_solver.advection, t, dt, fluid);
        }
    });
    m_projection_last = stats;
    m_projection_worst.merge(stats);
    return check;
}

template <class T, int dim>
void Simulation<T, dim>::set_mpm_wall_velocities(const std::vector<char>& mpm_solid) {
    // The face's normal velocity from the MPM grid nodes of that face (MAC cell corners are MPM
    // nodes: node = cell + the sparse grid's padding), averaged over its 2^(dim-1) corners.
    const int pad = SparseGrid<T, dim>::padding;
    for (int a = 0; a < dim; ++a)
        for (std::size_t i = 0; i < m_mac.size(); ++i) {
            if (m_mac.kind[a][i] != FaceKind::wall) continue;
            const std::int32_t lo = m_mac.neighbour(i, a, 0);
            const bool moving = mpm_solid[i] || (lo >= 0 && mpm_solid[std::size_t(lo)]);
            if (!moving) continue;
            const IVec<dim> g = m_mac.coords(i) + IVec<dim>::Constant(pad);
            T u = T(0);
            int n = 0;
            for (int c = 0; c < (1 << dim); ++c) {
                if ((c >> a) & 1) continue;
                IVec<dim> node = g;
                for (int b = 0; b < dim; ++b)
                    if ((c >> b) & 1) node[b] += 1;
                u += m_grid.node_velocity(node)[a];
                ++n;
            }
            m_mac.u[a][i] = u / T(n);
        }
}

template <class T, int dim>
std::vector<char> Simulation<T, dim>::projection_mask() const {
    std::vector<char> fluid(m_materials.size());
    for (std::size_t k = 0; k < m_materials.size(); ++k) fluid[k] = m_materials[k].projection();
    return fluid;
}

template <class T, int dim>
std::vector<Vec<T, dim>> Simulation<T, dim>::fluid_positions(const std::vector<char>& fluid) const {
    std::vector<Vec<T, dim>> xs;
    for (std::size_t i = 0; i < m_particles.size(); ++i)
        if (fluid[std::size_t(m_particles.material[i])]) xs.push_back(m_particles.x[i]);
    return xs;
}

template <class T, int dim>
double Simulation<T, dim>::fluid_volume() const {
    const std::vector<char> fluid = projection_mask();  // (also before the first step)
    MacGrid<T, dim> mac(m_plan.domain.min, m_plan.domain.max, m_dx);
    mac.rebuild(fluid_positions(fluid), QuadraticKernel::support);  // the densities' kernel
    return matpoint::fluid_volume(mac, cell_densities(mac, m_particles, fluid), m_fluid_density);
}

template <class T, int dim>
Totals<T, dim> Simulation<T, dim>::totals() const {
    Totals<T, dim> t;
    // APIC spin: sum_i w_ip (x_i - x_p) x C_p (x_i - x_p) = D axial(C_p), D = dx^2 / D^-1 (B-splines).
    double D = 0;
    if (m_plan.transfer == Transfer::apic) {
        dispatch_kernel(m_plan.kernel, [&](auto kernel) {
            using Kernel = decltype(kernel);
            if constexpr (Kernel::mls) D = double(m_dx) * double(m_dx) / Kernel::inertia_inverse;
        });
    }
    const auto& p = m_particles;
    for (std::size_t i = 0; i < p.size(); ++i) {  // serial: the same sum for any thread count
        const double m = double(p.m[i]);
        const Vec<double, dim> x = p.x[i].template cast<double>();
        const Vec<double, dim> v = p.v[i].template cast<double>();
        t.mass += m;
        t.momentum += m * v;
        t.kinetic_energy += 0.5 * m * v.squaredNorm();
        t.angular_momentum += m * cross<double, dim>(x, v);
        if (D > 0 && p.stores_C()) t.angular_momentum += (m * D) * axial<double, dim>(p.C[i].template cast<double>());
    }
    return t;
}

}  // namespace matpoint
