// The one preconditioned CG (core/pcg.h) on a small SPD system against a dense solve, with the
// identity and the Jacobi preconditioner, from zero and from a guess; and at its iteration limit it
// says so (converged = false, the residual it reached) instead of returning quietly.
#include <catch2/catch.hpp>

#include <random>

#include <Eigen/Dense>

#include "matpoint/core/pcg.h"

using namespace matpoint;

TEST_CASE("pcg: a random SPD system against a dense solve; the limit is reported", "[core][2d]") {
    const int n = 40;
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    Eigen::MatrixXd M(n, n);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) M(i, j) = u(rng);
    const Eigen::MatrixXd A = M * M.transpose() + n * Eigen::MatrixXd::Identity(n, n);
    std::vector<double> b(n);
    for (double& e : b) e = u(rng);
    const Eigen::VectorXd exact = A.ldlt().solve(Eigen::Map<const Eigen::VectorXd>(b.data(), n));
    auto multiply = [&](const std::vector<double>& x, std::vector<double>& y) {
        Eigen::Map<Eigen::VectorXd>(y.data(), n) = A * Eigen::Map<const Eigen::VectorXd>(x.data(), n);
    };
    auto identity = [](const std::vector<double>& r, std::vector<double>& z) { z = r; };
    auto jacobi = [&](const std::vector<double>& r, std::vector<double>& z) {
        for (int k = 0; k < n; ++k) z[std::size_t(k)] = r[std::size_t(k)] / A(k, k);
    };
    auto error = [&](const std::vector<double>& x) {
        return (Eigen::Map<const Eigen::VectorXd>(x.data(), n) - exact).norm() / exact.norm();
    };
    std::vector<double> x;
    const SolveReport plain = pcg(multiply, identity, b, x, 1e-13, 1.0, 200);
    CHECK(plain.converged);
    CHECK(error(x) < 1e-11);
    std::vector<double> guess(n, 0.1);
    const SolveReport pre = pcg(multiply, jacobi, b, guess, 1e-13, 1.0, 200);
    CHECK(pre.converged);
    CHECK(error(guess) < 1e-11);
    CHECK(pre.residual <= 1e-13);
    x.clear();
    const SolveReport limited = pcg(multiply, jacobi, b, x, 1e-13, 1.0, 3);
    CHECK(!limited.converged);
    CHECK(limited.iterations == 3);
    CHECK(limited.residual > 1e-13);
    // An empty system is solved at once.
    std::vector<double> none;
    CHECK(pcg(multiply, identity, std::vector<double>{}, none, 1e-6, 1.0, 10).iterations == 0);
}
