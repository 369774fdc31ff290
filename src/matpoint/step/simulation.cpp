#include "matpoint/step/simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/g2p/grid_to_particles.h"
#include "matpoint/grid_update/grid_update.h"
#include "matpoint/p2g/particles_to_grid.h"
#include "matpoint/particle_update/update_particles.h"

namespace matpoint {

namespace {
/// Adds the seconds since construction to `into` on destruction.
struct StageTimer {
    double& into;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    explicit StageTimer(double& s) : into(s) {}
    ~StageTimer() { into += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};
}  // namespace

template <class T, int dim>
Simulation<T, dim>::Simulation(const Domain<T, dim>& domain, T dx, const Vec<T, dim>& gravity,
                               const SolverSettings& solver)
    : m_dx(dx), m_solver(solver), m_grid(domain.min, dx) {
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
    // Land exactly on t_end in equal steps: no sliver step before a frame.
    if (remaining <= dt * T(1 + 1e-6)) return remaining;
    if (m_solver.fixed_dt > 0) return dt;
    const T steps = std::ceil(remaining / dt);
    return remaining / steps;
}

template <class T, int dim>
void Simulation<T, dim>::advance_one_step(T dt) {
    transfer_to_grid(dt);                                                           // (1) P2G
    update_grid(dt);                                                                // (2) grid update
    transfer_to_particles();                                                        // (3) G2P
    ParticleFailure f;                                                              // (4) particle update
    {
        StageTimer timer(m_times.particles);
        f = update_particles(m_particles, m_materials, m_grid, m_plan.domain, m_colliders, double(m_time), dt, m_max_speed);
    }
    m_time += dt;
    ++m_step;
    if (f.index >= 0) {
        const std::size_t i = std::size_t(f.index);
        const BodyInfo& b = m_bodies[std::size_t(m_particles.body[i])];
        throw SimulationError("step " + std::to_string(m_step) + ", t=" + format_number(double(m_time)) +
                              " s, particle " + std::to_string(m_particles.id[i]) + " (body \"" + b.name + "\", " +
                              m_materials[std::size_t(m_particles.material[i])].model_name() + "): " + f.what);
    }
}

template <class T, int dim>
StepSummary Simulation<T, dim>::advance_to(T t_end) {
    StepSummary s;
    s.dt_min = std::numeric_limits<double>::infinity();
    while (m_time < t_end) {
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
void Simulation<T, dim>::prepare() {
    m_prepared = true;
    if (!stores_F()) {
        m_particles.F.clear();
        m_particles.F.shrink_to_fit();
    }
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
void Simulation<T, dim>::update_grid(T dt) {
    StageTimer timer(m_times.grid);
    apply_grid_forces(m_grid, m_plan, dt);
    apply_boundary_conditions(m_grid, m_plan);
    if (!m_colliders.empty()) apply_collider_conditions(m_grid, m_colliders, double(m_time + dt));
}

template <class T, int dim>
void Simulation<T, dim>::transfer_to_particles() {
    StageTimer timer(m_times.g2p);
    dispatch_kernel(m_plan.kernel, [&](auto kernel) {
        grid_to_particles<decltype(kernel)>(m_grid, m_plan, m_particles);
    });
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
        if (D > 0) t.angular_momentum += (m * D) * axial<double, dim>(p.C[i].template cast<double>());
    }
    return t;
}

// The one place where the core is instantiated.
template class Simulation<double, 2>;
template class Simulation<double, 3>;
template class Simulation<float, 2>;
template class Simulation<float, 3>;

}  // namespace matpoint
