// Transfer conservation [Jiang et al. 2015, sec. 5]: P2G conserves mass and linear momentum to
// round-off (internal forces included: sum_i g_ip = 0); APIC P2G and G2P each conserve angular
// momentum, counting the particle spin m_p D axial(C_p), to round-off (symmetric Kirchhoff stress
// adds no torque).
#include <catch2/catch.hpp>

#include <random>

#include "../helpers.h"
#include "matpoint/g2p/grid_to_particles.h"
#include "matpoint/p2g/particles_to_grid.h"

using namespace matpoint;

namespace {

template <int dim>
struct GridTotals {
    double mass = 0;
    Vec<double, dim> momentum = Vec<double, dim>::Zero();
    AngularVec<double, dim> angular = AngularVec<double, dim>::Zero();
};

/// Totals of the grid right after P2G (velocity() holds momentum then).
template <int dim>
GridTotals<dim> grid_totals(const SparseGrid<double, dim>& g, bool momentum_stored) {
    GridTotals<dim> t;
    for (std::size_t i = 0; i < g.node_count(); ++i) {
        const double m = g.mass()[i];
        if (m <= 0) continue;
        const Vec<double, dim> p = momentum_stored ? g.velocity()[i] : Vec<double, dim>(m * g.velocity()[i]);
        t.mass += m;
        t.momentum += p;
        t.angular += cross<double, dim>(g.node_position(g.node_coords(i)), p);
    }
    return t;
}

template <int dim>
Simulation<double, dim> random_particles(KernelType kernel, Transfer transfer, std::mt19937& rng) {
    Domain<double, dim> d;
    d.min = Vec<double, dim>::Zero();
    d.max = Vec<double, dim>::Ones();
    SolverSettings s;
    s.kernel = kernel;
    s.transfer = transfer;
    Simulation<double, dim> sim(d, 0.05, Vec<double, dim>::Zero(), s);
    const int mat = sim.add_material(test::material_from<dim>(
        R"({"model": "neo_hookean", "density": 1000, "youngs_modulus": 1e5, "poisson_ratio": 0.3})"));
    test::add_body<dim>(sim, "blob", mat, test::sphere<dim>(Vec<double, dim>::Constant(0.5), 0.25), 4,
                        Vec<double, dim>::Zero());
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    auto& p = sim.particles();
    for (std::size_t i = 0; i < p.size(); ++i) {
        for (int a = 0; a < dim; ++a) p.v[i][a] = u(rng);
        p.C[i] = test::random_deformation<dim>(rng, 5.0) - Mat<double, dim>::Identity();
        p.F[i] = test::random_deformation<dim>(rng, 0.2);
        p.J[i] = p.F[i].determinant();
        p.x[i] += Vec<double, dim>::NullaryExpr([&] { return 0.01 * u(rng); });
    }
    sim.start();
    return sim;
}

template <int dim>
void check_conservation(KernelType kernel) {
    std::mt19937 rng(11);
    for (Transfer transfer : {Transfer::pic, Transfer::apic}) {
        INFO("dim " << dim << ", kernel " << int(kernel) << ", transfer " << to_string(transfer));
        Simulation<double, dim> sim = random_particles<dim>(kernel, transfer, rng);
        const Totals<double, dim> before = sim.totals();
        const double scale_p = before.mass * 1.0, scale_L = before.mass * 1.0;
        sim.transfer_to_grid(1e-4);  // with internal forces
        const GridTotals<dim> g = grid_totals(sim.grid(), true);
        CHECK(std::abs(g.mass - before.mass) < 1e-13 * before.mass);
        CHECK((g.momentum - before.momentum).norm() < 1e-13 * scale_p);
        if (transfer == Transfer::apic && kernel != KernelType::linear)
            CHECK((g.angular - before.angular_momentum).norm() < 1e-13 * scale_L);
    }
}

}  // namespace

TEST_CASE("p2g: mass and momentum to round-off, APIC angular momentum to round-off", "[p2g][2d][3d]") {
    for (KernelType k : {KernelType::linear, KernelType::quadratic, KernelType::cubic}) {
        check_conservation<2>(k);
        check_conservation<3>(k);
    }
}

TEST_CASE("p2g/g2p: an APIC round trip keeps angular momentum to round-off", "[p2g][g2p][2d][3d]") {
    auto round_trip = [](auto dim_tag, KernelType kernel) {
        constexpr int dim = decltype(dim_tag)::value;
        std::mt19937 rng(5);
        Simulation<double, dim> sim = random_particles<dim>(kernel, Transfer::apic, rng);
        for (auto& F : sim.particles().F) F.setIdentity();  // no internal force: pure transfer
        const Totals<double, dim> before = sim.totals();
        // The stages on their own: P2G, grid momentum -> velocity (the grid update without
        // forces), G2P.
        SparseGrid<double, dim> g(sim.domain().min, sim.dx());
        GridTotals<dim> grid;
        dispatch_kernel(kernel, [&](auto k) {
            using Kernel = decltype(k);
            g.rebuild(sim.particles(), k, false);
            particles_to_grid<Kernel>(sim.particles(), sim.materials(), MaterialMask{}, sim.plan(), 0.0, g);
            for (std::size_t i = 0; i < g.node_count(); ++i)
                g.velocity()[i] = g.mass()[i] > 0 ? Vec<double, dim>(g.velocity()[i] / g.mass()[i]) : Vec<double, dim>::Zero();
            grid = grid_totals(g, false);
            grid_to_particles<Kernel>(g, sim.materials(), MaterialMask{}, sim.plan(), sim.particles());
        });
        const Totals<double, dim> after = sim.totals();
        INFO("dim " << dim << " kernel " << int(kernel));
        CHECK((grid.angular - before.angular_momentum).norm() < 1e-13 * before.mass);
        CHECK((after.angular_momentum - grid.angular).norm() < 1e-13 * before.mass);
        CHECK((after.momentum - before.momentum).norm() < 1e-13 * before.mass);
    };
    round_trip(std::integral_constant<int, 2>{}, KernelType::quadratic);
    round_trip(std::integral_constant<int, 3>{}, KernelType::quadratic);
    round_trip(std::integral_constant<int, 2>{}, KernelType::cubic);
    round_trip(std::integral_constant<int, 3>{}, KernelType::cubic);
}
