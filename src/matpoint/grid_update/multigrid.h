#pragma once
/// (2) Multigrid preconditioner for the pressure systems (grid_update/pressure_projection.h), so
/// that the CG's iteration count stays nearly flat as the grid is refined [McAdams, Sifakis &
/// Teran 2010: a V-cycle of the sparse grid as CG's preconditioner].
///
/// The coarse levels are built algebraically from the fine matrix, so that they inherit every
/// boundary the fine one encodes (free surface at theta, walls, the fluid shares of cut and
/// coupled faces, pinned closed groups) without a geometric rediscretisation: the 2^dim cells of a
/// box (coordinates floor(g / 2)) aggregate into one coarse unknown, and the coarse matrix is the
/// Galerkin product A_c = R A P with piecewise-constant P and R = P^T:
///   A_c,IJ = -sum_{k in I, j in J} w_kj (J a face neighbour of I),
///   A_c,II = sum_{k in I} A_kk - sum_{k, j in I} w_kj,
/// again a weighted 2 dim-point matrix, symmetric and positive definite when A is. Smoother:
/// red-black Gauss-Seidel (colour = parity of the coordinate sum), `sweeps` red-black passes
/// down and black-red passes up, so that the V-cycle is a symmetric operator. Piecewise-constant
/// prolongation under-corrects smooth errors by about a factor 2 [Braess 1995]; the coarse
/// correction is scaled by `over_correction` (symmetric, so CG stays valid). The coarsest level
/// (at most 64 unknowns) is solved by dense Cholesky. Every loop is per row or in a fixed order:
/// bitwise the same result for any thread count.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include <Eigen/Dense>

#include "matpoint/core/parallel.h"
#include "matpoint/core/types.h"
#include "matpoint/grid/morton.h"
#include "matpoint/grid_update/poisson_system.h"

namespace matpoint {

class MultigridPreconditioner {
public:
    static constexpr int sweeps = 2;
    static constexpr double over_correction = 1.8;
    static constexpr std::size_t coarsest = 64;

    /// P: the fine matrix; coords: the cell coordinates of each of its unknowns (non-negative).
    template <int dim>
    MultigridPreconditioner(const PoissonSystem& P, const std::vector<IVec<dim>>& coords) {
        // Level 1 onwards runs in Morton order; the fine level keeps P's order and maps into it.
        const std::size_t n = P.cell.size();
        std::vector<std::uint64_t> key(n);
        for (std::size_t k = 0; k < n; ++k) key[k] = morton_encode<dim>(coords[k]);
        m_order.resize(n);
        std::iota(m_order.begin(), m_order.end(), 0u);
        std::sort(m_order.begin(), m_order.end(), [&](std::uint32_t x, std::uint32_t y) { return key[x] < key[y]; });
        m_levels.push_back(Level{P, {}, {}, {}, {}, {}});
        Level& fine = m_levels[0];
        if (fine.A.weight.empty()) fine.A.weight.assign(P.neighbours.size(), 1.0);
        set_colours(fine, coords);
        if (n > coarsest) {
            std::vector<std::uint64_t> sorted_key(n), coarse_key;
            std::vector<IVec<dim>> c(n), coarse;
            for (std::size_t e = 0; e < n; ++e) sorted_key[e] = key[m_order[e]], c[e] = coords[m_order[e]];
            Level sorted = permuted(fine);
            m_levels.push_back(coarsen(sorted, sorted_key, c, coarse_key, coarse));
            m_levels[0].parent.resize(n);
            for (std::size_t e = 0; e < n; ++e) m_levels[0].parent[m_order[e]] = sorted.parent[e];
            m_levels[1].children = m_order;  // level 1's children in level-0 numbering, grouped
            set_colours(m_levels[1], coarse);
            // A level whose cells all lie 2 apart (scattered drops) does not shrink, but the halved
            // coordinates merge within a few more: never stop early (the coarsest level's dense
            // factor must stay small). 40 levels cover any Morton coordinate.
            while (m_levels.back().A.cell.size() > coarsest && m_levels.size() < 40) {
                std::vector<std::uint64_t> next_key;
                std::vector<IVec<dim>> next_coords;
                Level next = coarsen(m_levels.back(), coarse_key, coarse, next_key, next_coords);
                next.children.resize(m_levels.back().A.cell.size());
                std::iota(next.children.begin(), next.children.end(), 0u);
                set_colours(next, next_coords);
                m_levels.push_back(std::move(next));
                coarse_key = std::move(next_key);
                coarse = std::move(next_coords);
            }
            m_levels.back().parent.clear();
        }
        factor_coarsest();
    }

    std::size_t levels() const { return m_levels.size(); }

    /// Per level the solution and right-hand side of a V-cycle: one per solve, so that solves
    /// with the same preconditioner may run at the same time.
    struct Workspace {
        std::vector<std::vector<double>> x, b;
    };
    Workspace workspace() const {
        Workspace w;
        for (const Level& L : m_levels) w.x.emplace_back(L.A.cell.size()), w.b.emplace_back(L.A.cell.size());
        return w;
    }

    /// z = M^-1 r: one V-cycle from z = 0.
    void apply(const std::vector<double>& r, std::vector<double>& z, Workspace& w) const {
        w.b[0] = r;
        cycle(0, w);
        z = w.x[0];
    }
    void apply(const std::vector<double>& r, std::vector<double>& z) const {
        Workspace w = workspace();
        apply(r, z, w);
    }

private:
    /// One colour's rows in sweep order, contiguous: row k, 1 / A_kk (0 where A_kk <= 0: x_k stays
    /// 0), and the 2 dim links (j, w_kj); a missing link points at k itself with weight 0, so the
    /// sweep has no branch (0 x_k adds nothing).
    struct Rows {
        std::vector<std::uint32_t> row;
        std::vector<double> inverse_diag;
        std::vector<std::uint32_t> link;
        std::vector<double> weight;
    };

    struct Level {
        PoissonSystem A;                    ///< weight always filled
        std::vector<std::int32_t> parent;   ///< coarse unknown of each unknown (all but the coarsest)
        Rows red, black;  ///< the rows of each colour, laid out for relax
        /// The children (on the level above) of each unknown: children[child_start[I] ..
        /// child_start[I + 1]) (for level 1 the Morton order of level 0, then the identity).
        std::vector<std::uint32_t> children, child_start;
    };

    /// The next level of `fine`, whose unknowns are in increasing Morton order of their
    /// coordinates c (key): halving every coordinate drops each key's lowest dim bits, so the
    /// coarse keys come sorted and a coarse unknown is a run of equal shifted keys. The coarse
    /// links are found from the fine ones (a fine link leaving I lands in I's neighbour along the
    /// same direction).
    template <int dim>
    static Level coarsen(Level& fine, const std::vector<std::uint64_t>& key, const std::vector<IVec<dim>>& c,
                         std::vector<std::uint64_t>& coarse_key, std::vector<IVec<dim>>& coarse) {
        const std::size_t n = fine.A.cell.size();
        const auto W = std::size_t(fine.A.width);
        fine.parent.resize(n);
        coarse_key.clear();
        coarse.clear();
        for (std::size_t k = 0; k < n; ++k) {
            const std::uint64_t ck = key[k] >> dim;
            if (coarse_key.empty() || coarse_key.back() != ck) coarse_key.push_back(ck), coarse.push_back(half(c[k]));
            fine.parent[k] = std::int32_t(coarse_key.size() - 1);
        }
        const std::size_t nc = coarse_key.size();
        Level next{PoissonSystem{}, {}, {}, {}, {}, {}};
        PoissonSystem& A = next.A;
        A.width = fine.A.width;
        A.cell.resize(nc);
        std::iota(A.cell.begin(), A.cell.end(), 0);
        A.diag.assign(nc, 0.0);
        A.neighbours.assign(nc * W, -1);
        A.weight.assign(nc * W, 0.0);
        for (std::size_t k = 0; k < n; ++k) {
            const auto I = std::size_t(fine.parent[k]);
            A.diag[I] += fine.A.diag[k];
            for (std::size_t m = 0; m < W; ++m) {
                const std::int32_t j = fine.A.neighbours[k * W + m];
                if (j < 0) continue;
                const double w = fine.A.weight[k * W + m];
                const std::int32_t J = fine.parent[std::size_t(j)];
                if (std::size_t(J) == I) {
                    A.diag[I] -= w;
                } else {
                    A.neighbours[I * W + m] = J;
                    A.weight[I * W + m] += w;
                }
            }
        }
        // The children of each coarse unknown (consecutive: the fine unknowns are in key order).
        next.child_start.assign(nc + 1, 0);
        for (std::size_t k = 0; k < n; ++k) ++next.child_start[std::size_t(fine.parent[k]) + 1];
        for (std::size_t I = 0; I < nc; ++I) next.child_start[I + 1] += next.child_start[I];
        return next;
    }

    template <int dim>
    static IVec<dim> half(const IVec<dim>& g) {
        IVec<dim> h;
        for (int a = 0; a < dim; ++a) h[a] = g[a] >> 1;
        return h;
    }

    /// The level with its unknowns renumbered in m_order (only its matrix: for coarsening).
    Level permuted(const Level& L) const {
        const std::size_t n = L.A.cell.size();
        const auto W = std::size_t(L.A.width);
        std::vector<std::int32_t> rank(n);
        for (std::size_t e = 0; e < n; ++e) rank[m_order[e]] = std::int32_t(e);
        Level S{PoissonSystem{}, {}, {}, {}, {}, {}};
        S.A.width = L.A.width;
        S.A.cell.resize(n);
        S.A.diag.resize(n);
        S.A.neighbours.resize(n * W);
        S.A.weight.resize(n * W);
        for (std::size_t e = 0; e < n; ++e) {
            const std::size_t k = m_order[e];
            S.A.diag[e] = L.A.diag[k];
            for (std::size_t m = 0; m < W; ++m) {
                const std::int32_t j = L.A.neighbours[k * W + m];
                S.A.neighbours[e * W + m] = j < 0 ? -1 : rank[std::size_t(j)];
                S.A.weight[e * W + m] = L.A.weight[k * W + m];
            }
        }
        return S;
    }

    template <int dim>
    static void set_colours(Level& level, const std::vector<IVec<dim>>& c) {
        std::vector<std::uint32_t> red, black;
        for (std::size_t k = 0; k < c.size(); ++k) (c[k].sum() % 2 == 0 ? red : black).push_back(std::uint32_t(k));
        level.red = rows_of(level.A, red);
        level.black = rows_of(level.A, black);
    }

    static Rows rows_of(const PoissonSystem& A, const std::vector<std::uint32_t>& rows) {
        const auto W = std::size_t(A.width);
        Rows R;
        R.row = rows;
        R.inverse_diag.resize(rows.size());
        R.link.resize(rows.size() * W);
        R.weight.resize(rows.size() * W);
        for (std::size_t e = 0; e < rows.size(); ++e) {
            const std::size_t k = rows[e];
            R.inverse_diag[e] = A.diag[k] > 0 ? 1.0 / A.diag[k] : 0.0;
            for (std::size_t m = 0; m < W; ++m) {
                const std::int32_t j = A.neighbours[k * W + m];
                R.link[e * W + m] = j >= 0 ? std::uint32_t(j) : std::uint32_t(k);
                R.weight[e * W + m] = j >= 0 ? A.weight[k * W + m] : 0.0;
            }
        }
        return R;
    }

    void factor_coarsest() {
        const PoissonSystem& A = m_levels.back().A;
        const std::size_t n = A.cell.size();
        Eigen::MatrixXd M = Eigen::MatrixXd::Zero(Eigen::Index(n), Eigen::Index(n));
        for (std::size_t k = 0; k < n; ++k) {
            M(Eigen::Index(k), Eigen::Index(k)) = A.diag[k] > 0 ? A.diag[k] : 1.0;
            for (int m = 0; m < A.width; ++m) {
                const std::int32_t j = A.neighbours[k * std::size_t(A.width) + std::size_t(m)];
                if (j >= 0) M(Eigen::Index(k), Eigen::Index(j)) = -A.link(k, m);
            }
        }
        m_coarsest.compute(M);
    }

    /// Red-black Gauss-Seidel on the rows of one colour: x_k = (b_k + sum_j w_kj x_j) / A_kk.
    static void relax(const Rows& R, int width, const std::vector<double>& b, std::vector<double>& x) {
        if (width == 4) return relax<4>(R, b, x);
        relax<6>(R, b, x);
    }
    template <int W>
    static void relax(const Rows& R, const std::vector<double>& b, std::vector<double>& x) {
        parallel_ranges(R.row.size(), 4096, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t e = r.begin(); e != r.end(); ++e) {
                const std::size_t k = R.row[e];
                double s = b[k];
                for (std::size_t m = 0; m < std::size_t(W); ++m) s += R.weight[e * W + m] * x[R.link[e * W + m]];
                x[k] = s * R.inverse_diag[e];
            }
        });
    }

    void cycle(std::size_t l, Workspace& w) const {
        const Level& L = m_levels[l];
        std::vector<double>& x = w.x[l];
        const std::vector<double>& b = w.b[l];
        if (l + 1 == m_levels.size()) {
            Eigen::Map<const Eigen::VectorXd> rhs(b.data(), Eigen::Index(b.size()));
            Eigen::Map<Eigen::VectorXd>(x.data(), Eigen::Index(x.size())) = m_coarsest.solve(rhs);
            return;
        }
        std::fill(x.begin(), x.end(), 0.0);
        for (int s = 0; s < sweeps; ++s) relax(L.red, L.A.width, b, x), relax(L.black, L.A.width, b, x);
        // Restriction of the residual: the sum over each coarse unknown's children.
        const Level& C = m_levels[l + 1];
        std::vector<double>& bc = w.b[l + 1];
        const auto W = std::size_t(L.A.width);
        parallel_ranges(bc.size(), 2048, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t I = r.begin(); I != r.end(); ++I) {
                double sum = 0;
                for (std::uint32_t e = C.child_start[I]; e < C.child_start[I + 1]; ++e) {
                    const std::size_t k = C.children[e];
                    double res = b[k] - L.A.diag[k] * x[k];
                    for (std::size_t m = 0; m < W; ++m) {
                        const std::int32_t j = L.A.neighbours[k * W + m];
                        if (j >= 0) res += L.A.weight[k * W + m] * x[std::size_t(j)];
                    }
                    sum += res;
                }
                bc[I] = sum;
            }
        });
        cycle(l + 1, w);
        const std::vector<double>& xc = w.x[l + 1];
        parallel_ranges(x.size(), 8192, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) x[k] += over_correction * xc[std::size_t(L.parent[k])];
        });
        for (int s = 0; s < sweeps; ++s) relax(L.black, L.A.width, b, x), relax(L.red, L.A.width, b, x);
    }

    std::vector<Level> m_levels;
    std::vector<std::uint32_t> m_order;  ///< the fine unknowns in Morton order (level 1's children)
    Eigen::LLT<Eigen::MatrixXd> m_coarsest;
};

}  // namespace matpoint
