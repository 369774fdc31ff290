// The multigrid preconditioner (grid_update/multigrid.h) as CG needs it: a symmetric, positive
// definite operator (checked on an irregular fluid region with ghost-fluid and fluid-share
// weights), and pressure solves whose iteration count stays nearly flat under refinement, the
// property that McAdams, Sifakis & Teran 2010 build their MGPCG for (while MIC(0)'s grows like the
// cells per axis).
#include <catch2/catch.hpp>

#include <random>

#include "matpoint/grid_update/mac_update.h"
#include "matpoint/grid_update/multigrid.h"
#include "matpoint/grid_update/pressure_projection.h"

using namespace matpoint;

namespace {

/// A tank of n^dim fluid cells (the domain n wide, 2 n high along the last axis: air above).
template <int dim>
MacGrid<double, dim> tank(int n) {
    Vec<double, dim> hi = Vec<double, dim>::Ones();
    hi[dim - 1] = 2;
    MacGrid<double, dim> mac(Vec<double, dim>::Zero(), hi, 1.0 / n);
    std::vector<Vec<double, dim>> x;
    IVec<dim> cells = IVec<dim>::Constant(n);
    for (int k = 0; k < cells.prod(); ++k) {
        IVec<dim> g;
        for (int a = 0, r = k; a < dim; ++a, r /= n) g[a] = r % n;
        x.push_back(mac.cell_centre(g));
    }
    mac.rebuild(x, 1);
    label_cells(mac, std::vector<Collider<dim>>{}, 0.0);
    return mac;
}

template <int dim>
int iterations(const MacGrid<double, dim>& mac, PressurePreconditioner kind) {
    const PoissonSystem P = poisson_system(mac);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<double> b(P.cell.size()), x;
    for (double& e : b) e = u(rng);
    const SolveReport r = solve_poisson(mac, P, kind, b, x, 1e-8, 1.0, 5000);
    CHECK(r.converged);
    return r.iterations;
}

}  // namespace

TEST_CASE("multigrid: the V-cycle is symmetric and positive definite on weighted irregular systems",
          "[grid_update][projection][2d][3d]") {
    auto check = [](auto dim_tag) {
        constexpr int dim = decltype(dim_tag)::value;
        std::mt19937 rng(8);
        std::uniform_real_distribution<double> u(-1, 1), share(0.2, 1.0);
        const int n = dim == 2 ? 40 : 12;
        MacGrid<double, dim> mac(Vec<double, dim>::Zero(), Vec<double, dim>::Ones(), 1.0 / n);
        std::vector<Vec<double, dim>> x;
        for (int k = 0; k < (dim == 2 ? 1200 : 1500); ++k) {
            Vec<double, dim> p;
            for (int a = 0; a < dim; ++a) p[a] = 0.5 + 0.45 * u(rng);
            x.push_back(p);
        }
        mac.rebuild(x, 2);
        label_cells(mac, std::vector<Collider<dim>>{}, 0.0);
        std::vector<double> surface(mac.size());
        for (double& s : surface) s = 0.5 * (1 + u(rng));  // ghost-fluid distances in (0, 1)
        std::array<std::vector<double>, std::size_t(dim)> shares;
        for (auto& s : shares) {
            s.resize(mac.size());
            for (double& e : s) e = share(rng);
        }
        const PoissonSystem P = poisson_system(mac, surface, &shares);
        std::vector<IVec<dim>> coords(P.cell.size());
        for (std::size_t k = 0; k < coords.size(); ++k) coords[k] = mac.coords(std::size_t(P.cell[k]));
        const MultigridPreconditioner M(P, coords);
        INFO("dim " << dim << ", " << P.cell.size() << " unknowns, " << M.levels() << " levels");
        CHECK(M.levels() >= 3);
        std::vector<double> a(P.cell.size()), b(P.cell.size()), Ma, Mb;
        for (std::size_t k = 0; k < a.size(); ++k) a[k] = u(rng), b[k] = u(rng);
        M.apply(a, Ma);
        M.apply(b, Mb);
        double ab = 0, ba = 0, aa = 0, scale = 0;
        for (std::size_t k = 0; k < a.size(); ++k) ab += b[k] * Ma[k], ba += a[k] * Mb[k], aa += a[k] * Ma[k];
        for (std::size_t k = 0; k < a.size(); ++k) scale += std::abs(b[k] * Ma[k]);
        CHECK(std::abs(ab - ba) <= 1e-12 * scale);
        CHECK(aa > 0);
    };
    check(std::integral_constant<int, 2>{});
    check(std::integral_constant<int, 3>{});
}

TEST_CASE("multigrid: CG iterations stay within 2x from 32^2 to 128^2 cells (2D) and 8^3 to 32^3 (3D), "
          "MIC(0)'s grow",
          "[grid_update][projection][2d][3d]") {
    auto check = [](auto dim_tag, int n0) {
        constexpr int dim = decltype(dim_tag)::value;
        std::vector<int> mg, mic;
        for (int n = n0; n <= 4 * n0; n *= 2) {
            const MacGrid<double, dim> mac = tank<dim>(n);
            mg.push_back(iterations(mac, PressurePreconditioner::multigrid));
            mic.push_back(iterations(mac, PressurePreconditioner::mic0));
        }
        INFO("dim " << dim << ": multigrid " << mg[0] << ", " << mg[1] << ", " << mg[2] << "; MIC(0) " << mic[0] << ", "
                    << mic[1] << ", " << mic[2]);
        CHECK(*std::max_element(mg.begin(), mg.end()) <= 2 * *std::min_element(mg.begin(), mg.end()));
        CHECK(mic[2] > 1.5 * mic[0]);
        CHECK(mg[2] < mic[2]);
    };
    check(std::integral_constant<int, 2>{}, 32);
    check(std::integral_constant<int, 3>{}, 8);
}

TEST_CASE("multigrid: scattered single cells (drops two cells apart) still coarsen to a small dense level",
          "[grid_update][projection][2d]") {
    // Every other cell of a 64 x 64 domain is fluid: no two unknowns are neighbours, and halving the
    // coordinates once merges none of them; the levels must go on until the coarsest is small.
    const int n = 64;
    MacGrid<double, 2> mac(Vec<double, 2>::Zero(), Vec<double, 2>::Ones(), 1.0 / n);
    std::vector<Vec<double, 2>> x;
    for (int i = 0; i < n; i += 2)
        for (int j = 0; j < n; j += 2) x.push_back(mac.cell_centre(IVec<2>(i, j)));
    mac.rebuild(x, 1);
    label_cells(mac, std::vector<Collider<2>>{}, 0.0);
    const PoissonSystem P = poisson_system(mac);
    REQUIRE(P.cell.size() == std::size_t(n * n / 4));
    std::vector<IVec<2>> coords(P.cell.size());
    for (std::size_t k = 0; k < coords.size(); ++k) coords[k] = mac.coords(std::size_t(P.cell[k]));
    const MultigridPreconditioner M(P, coords);
    CHECK(M.levels() >= 3);
    std::vector<double> b(P.cell.size(), 1.0), xs;
    const SolveReport r = solve_poisson(mac, P, PressurePreconditioner::multigrid, b, xs, 1e-10, 1.0, 100);
    CHECK(r.converged);
}
