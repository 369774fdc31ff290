// The pressure projection's pieces on small MAC grids, each against a case solved by hand or by a
// dense solve [Bridson 2015, ch. 5]: the Poisson matrix of a fluid column under air, its solution
// (the column at rest on the floor: the downward flow stops, p linear in depth), the pinned closed
// box, and MIC(0)-preconditioned CG against Eigen's dense LDL^T on irregular fluid regions.
#include <catch2/catch.hpp>

#include <random>

#include <Eigen/Dense>

#include "matpoint/grid_update/mac_update.h"
#include "matpoint/grid_update/pressure_projection.h"

using namespace matpoint;

namespace {

/// A MAC grid of the domain [0, n dx] per axis with the given cells marked fluid (the rest of
/// the domain air, outside solid walls).
template <int dim>
MacGrid<double, dim> grid_with_fluid(const IVec<dim>& cells, double dx, const std::vector<IVec<dim>>& fluid) {
    MacGrid<double, dim> mac(Vec<double, dim>::Zero(), (cells.template cast<double>() * dx).eval(), dx);
    std::vector<Vec<double, dim>> x;
    for (const IVec<dim>& g : fluid) x.push_back(mac.cell_centre(g));
    // Every domain cell active (reach: the whole domain), fluid where a particle is.
    std::vector<Vec<double, dim>> all = x;
    for (int k = 0; k < cells.prod(); ++k) {
        IVec<dim> g;
        int r = k;
        for (int a = 0; a < dim; ++a) g[a] = r % cells[a], r /= cells[a];
        all.push_back(mac.cell_centre(g));
    }
    mac.rebuild(all, 1);
    for (std::size_t i = 0; i < mac.size(); ++i)
        if (mac.label[i] != CellLabel::solid) mac.label[i] = CellLabel::air;
    for (const IVec<dim>& g : fluid) mac.label[std::size_t(mac.find(g))] = CellLabel::fluid;
    mac.classify_faces();
    return mac;
}

/// The dense matrix of P (by products with unit vectors).
Eigen::MatrixXd dense(const PoissonSystem& P) {
    const std::size_t n = P.cell.size();
    Eigen::MatrixXd A(n, n);
    std::vector<double> e(n), y(n);
    for (std::size_t k = 0; k < n; ++k) {
        std::fill(e.begin(), e.end(), 0.0);
        e[k] = 1;
        P.multiply(e, y);
        for (std::size_t j = 0; j < n; ++j) A(Eigen::Index(j), Eigen::Index(k)) = y[j];
    }
    return A;
}

}  // namespace

TEST_CASE("poisson: a column of three fluid cells under air, solved by hand", "[grid_update][projection][2d]") {
    const double dx = 0.1, rho = 1000, dt = 0.01;
    MacGrid<double, 2> mac = grid_with_fluid<2>(IVec<2>(1, 4), dx, {IVec<2>(0, 0), IVec<2>(0, 1), IVec<2>(0, 2)});
    const PoissonSystem P = poisson_system(mac);
    REQUIRE(P.cell.size() == 3);
    // Unknowns in Morton order are the cells bottom to top: floor below cell 0, air above cell 2.
    //   A = [[1, -1, 0], [-1, 2, -1], [0, -1, 2]]
    const Eigen::MatrixXd A = dense(P);
    Eigen::MatrixXd expected(3, 3);
    expected << 1, -1, 0, -1, 2, -1, 0, -1, 2;
    CHECK((A - expected).norm() == 0);
    CHECK(P.closed.empty());  // it touches air: no null space
    // Falling at 1 m/s onto the floor: u = -1 on the faces above the floor. The divergence is
    // -1/dx in the bottom cell only, b = (1, 0, 0), so q = A^-1 b = (3, 2, 1): the flow stops and
    // p = q rho dx / dt grows linearly with depth.
    for (int j = 1; j <= 3; ++j) mac.u[1][std::size_t(mac.find(IVec<2>(0, j)))] = -1.0;
    const SolveReport r = project_pressure(mac, P, rho, dt, 1e-13);
    CHECK(r.converged);
    for (int j = 1; j <= 3; ++j) CHECK(std::abs(mac.u[1][std::size_t(mac.find(IVec<2>(0, j)))]) < 1e-12);
    for (int j = 0; j < 3; ++j)
        CHECK(mac.pressure[std::size_t(mac.find(IVec<2>(0, j)))] == Approx((3 - j) * rho * dx / dt).epsilon(1e-12));
    // Ghost fluid: p = 0 at the surface half a cell above the top centre, so the top link weighs
    // 1 / 0.5 and the top diagonal becomes 1 + 2.
    std::vector<double> surface(mac.size(), 0.0);
    surface[std::size_t(mac.find(IVec<2>(0, 2)))] = 0.5;
    CHECK(dense(poisson_system(mac, surface))(2, 2) == 3.0);
}

TEST_CASE("poisson: a closed box of fluid has the constant null space: pinned and made compatible",
          "[grid_update][projection][2d]") {
    std::vector<IVec<2>> fluid;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 2; ++j) fluid.push_back(IVec<2>(i, j));
    const MacGrid<double, 2> mac = grid_with_fluid<2>(IVec<2>(3, 2), 0.1, fluid);
    const PoissonSystem P = poisson_system(mac);
    REQUIRE(P.closed.size() == 1);
    const std::int32_t pin = P.closed[0];
    const Eigen::MatrixXd A = dense(P);
    // The pinned unknown decouples (its row and column are e_pin), the rest is SPD.
    for (Eigen::Index k = 0; k < A.rows(); ++k) {
        if (k == pin) continue;
        CHECK(A(pin, k) == 0);
        CHECK(A(k, pin) == 0);
    }
    CHECK(Eigen::LDLT<Eigen::MatrixXd>(A).isPositive());
    const std::vector<double> b0 = {1, 2, 3, 4, 5, 6};
    std::vector<double> b = b0;
    P.make_compatible(b);
    // Mean-free (mean 3.5), then the pinned entry set to 0: the others sum to minus its share.
    double sum = 0;
    for (std::size_t k = 0; k < b.size(); ++k) sum += b[k];
    CHECK(b[std::size_t(pin)] == 0);
    CHECK(std::abs(sum - (3.5 - b0[std::size_t(pin)])) < 1e-12);
}

TEST_CASE("CG with MIC(0) and with multigrid matches a dense LDL^T solve on irregular fluid regions, and stops "
          "at its limit with converged = false",
          "[grid_update][projection][2d][3d]") {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    auto check = [&](auto dim_tag, PressurePreconditioner kind) {
        constexpr int dim = decltype(dim_tag)::value;
        const IVec<dim> cells = IVec<dim>::Constant(dim == 2 ? 12 : 6);
        std::vector<IVec<dim>> fluid;
        for (int k = 0; k < cells.prod(); ++k) {
            IVec<dim> g;
            int r = k;
            for (int a = 0; a < dim; ++a) g[a] = r % cells[a], r /= cells[a];
            if (u(rng) < 0.5) fluid.push_back(g);  // three quarters fluid, scattered air pockets
        }
        const MacGrid<double, dim> mac = grid_with_fluid<dim>(cells, 0.05, fluid);
        const PoissonSystem P = poisson_system(mac);
        const std::size_t n = P.cell.size();
        std::vector<double> b(n);
        for (double& e : b) e = u(rng);
        P.make_compatible(b);
        std::vector<double> x;
        const SolveReport r = solve_poisson(mac, P, kind, b, x, 1e-13, 1.0, 1000);
        INFO("dim " << dim << ", " << to_string(kind) << ", " << n << " unknowns, " << r.iterations << " iterations");
        CHECK(r.converged);
        const Eigen::MatrixXd A = dense(P);
        const Eigen::VectorXd xd = A.ldlt().solve(Eigen::Map<const Eigen::VectorXd>(b.data(), Eigen::Index(n)));
        CHECK((Eigen::Map<const Eigen::VectorXd>(x.data(), Eigen::Index(n)) - xd).norm() < 1e-10 * xd.norm());
        // The preconditioner pays: far fewer iterations than unknowns.
        CHECK(r.iterations < int(n) / 4);
        const SolveReport limited = solve_poisson(mac, P, kind, b, x, 1e-13, 1.0, 2);
        CHECK(!limited.converged);
        CHECK(limited.iterations == 2);
        CHECK(limited.residual > 1e-13);
    };
    for (PressurePreconditioner kind : {PressurePreconditioner::mic0, PressurePreconditioner::multigrid}) {
        check(std::integral_constant<int, 2>{}, kind);
        check(std::integral_constant<int, 3>{}, kind);
    }
}

TEST_CASE("the free surface's distance from a cell's density: the closed-form inverse of the quadratic B-spline's "
          "cumulative integral F(s) = f, on all three of F's pieces",
          "[grid_update][projection][2d]") {
    // F (QuadraticKernel::cdf) is itself checked against its definition in test_bspline.cpp.
    double worst = 0, previous = -2;
    for (int k = 0; k <= 6000; ++k) {
        const double f = k / 6000.0, s = inverse_quadratic_bspline_cdf(f);
        worst = std::max(worst, std::abs(QuadraticKernel::cdf(s) - f));
        CHECK(s > previous);  // strictly increasing, as F is on [-1.5, 1.5]
        previous = s;
    }
    CHECK(worst < 1e-14);
    CHECK(inverse_quadratic_bspline_cdf(0.0) == -1.5);
    CHECK(inverse_quadratic_bspline_cdf(0.5) == Approx(0.0).margin(1e-15));
    CHECK(inverse_quadratic_bspline_cdf(5.0 / 6.0) == Approx(0.5).margin(1e-15));  // the pieces meet at s = +-1/2
    CHECK(inverse_quadratic_bspline_cdf(1.0 / 6.0) == Approx(-0.5).margin(1e-15));
    CHECK(inverse_quadratic_bspline_cdf(1.0) == 1.5);
    CHECK(inverse_quadratic_bspline_cdf(1.3) == 1.5);
}
