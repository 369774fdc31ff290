#pragma once
/// (2) The linear systems of the pressure solves on the fluid cells of the MAC grid: the weighted
/// 2 dim-point matrix (PoissonSystem), the pinning of groups without a free surface, and the
/// MIC(0) preconditioner [Bridson 2015, ch. 5]. Built by poisson_system
/// (grid_update/pressure_projection.h); the multigrid preconditioner is grid_update/multigrid.h.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "matpoint/core/parallel.h"

namespace matpoint {

/// The fluid-cell Poisson matrix: unknown k <-> cell index, the unknown neighbours of each
/// unknown and its diagonal n_k.
struct PoissonSystem {
    std::vector<std::int32_t> cell;        ///< cell index of unknown k
    std::vector<std::int32_t> unknown;     ///< unknown of each cell, -1 if none
    std::vector<std::int32_t> neighbours;  ///< 2 dim per unknown, -1 where none
    std::vector<double> diag;
    /// Link weight per neighbour slot (the fluid share of the face between the two cells, in
    /// (0, 1]); empty: every link weighs 1. A_kj = -weight.
    std::vector<double> weight;
    int width = 0;  ///< 2 dim

    double link(std::size_t k, int m) const { return weight.empty() ? 1.0 : weight[k * std::size_t(width) + std::size_t(m)]; }
    /// Connected groups of fluid cells that touch no air (a closed box, a pocket sealed by
    /// solids): each has the constant null space, so its first cell is pinned at q = 0 and its
    /// right-hand side made mean-free. component: per unknown, the index into `closed`, or -1.
    std::vector<std::int32_t> component;
    std::vector<std::int32_t> closed;  ///< pinned unknown of each closed group

    /// Makes b compatible: mean-free over each closed group, 0 at its pinned cell.
    void make_compatible(std::vector<double>& b) const {
        if (closed.empty()) return;
        std::vector<double> sum(closed.size(), 0.0);
        std::vector<double> count(closed.size(), 0.0);
        for (std::size_t k = 0; k < b.size(); ++k)
            if (component[k] >= 0) sum[std::size_t(component[k])] += b[k], count[std::size_t(component[k])] += 1;
        for (std::size_t k = 0; k < b.size(); ++k)
            if (component[k] >= 0) b[k] -= sum[std::size_t(component[k])] / count[std::size_t(component[k])];
        for (std::int32_t k : closed) b[std::size_t(k)] = 0;
    }

    /// y = A x (row by row in parallel: each row's sum in a fixed order).
    void multiply(const std::vector<double>& x, std::vector<double>& y) const {
        parallel_ranges(cell.size(), 4096, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                double s = diag[k] * x[k];
                for (int n = 0; n < width; ++n) {
                    const std::int32_t j = neighbours[k * std::size_t(width) + std::size_t(n)];
                    if (j >= 0) s -= link(k, n) * x[std::size_t(j)];
                }
                y[k] = s;
            }
        });
    }
};

/// Connected groups of unknowns (flood fill in unknown order: deterministic) that touch no air and
/// are not open (open[k]: a moving solid takes up its pressure) are closed: each gets its first
/// unknown pinned at q = 0, whose links are cut (its neighbours see it as a Dirichlet cell).
inline void pin_closed_groups(PoissonSystem& P, const std::vector<char>& open) {
    const std::size_t n = P.cell.size();
    const auto W = std::size_t(P.width);
    std::vector<std::int32_t> group(n, -1), stack;
    std::int32_t groups = 0;
    P.component.assign(n, -1);
    for (std::size_t k0 = 0; k0 < n; ++k0) {
        if (group[k0] >= 0) continue;
        std::vector<std::int32_t> members;
        bool is_open = false;
        stack.assign(1, std::int32_t(k0));
        group[k0] = groups;
        while (!stack.empty()) {
            const std::int32_t k = stack.back();
            stack.pop_back();
            members.push_back(k);
            is_open = is_open || open[std::size_t(k)];
            for (std::size_t m = 0; m < W; ++m) {
                const std::int32_t j = P.neighbours[std::size_t(k) * W + m];
                if (j >= 0 && group[std::size_t(j)] < 0) group[std::size_t(j)] = groups, stack.push_back(j);
            }
        }
        ++groups;
        if (is_open) continue;
        const std::int32_t pin = *std::min_element(members.begin(), members.end());
        for (std::int32_t k : members) P.component[std::size_t(k)] = std::int32_t(P.closed.size());
        P.closed.push_back(pin);
    }
    std::vector<char> is_pin(n, 0);
    for (std::int32_t k : P.closed) {
        is_pin[std::size_t(k)] = 1;
        // A fluid cell with no face open to the liquid (shut in by a body's cells) is a group of
        // its own with diagonal 0: 1 keeps the pinned row q = 0 (a zero pivot made MIC(0) 1/0).
        if (!(P.diag[std::size_t(k)] > 0)) P.diag[std::size_t(k)] = 1;
    }
    if (!P.closed.empty())
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t m = 0; m < W; ++m) {
                std::int32_t& j = P.neighbours[k * W + m];
                if (j >= 0 && (is_pin[std::size_t(j)] || is_pin[k])) j = -1;
            }
}

/// MIC(0) factor: precon_k = 1 / sqrt(e_k) [Bridson 2015, fig. 5.7], for any fixed order and
/// link weights w (A_kj = -w_kj): e_k = A_kk - sum_{j < k} (w_kj precon_j)^2 (1 + tau sum_l w_jl / w_kj),
/// l the later neighbours of j other than k.
inline std::vector<double> mic0_factor(const PoissonSystem& P, double tau = 0.97, double sigma = 0.25) {
    const std::size_t n = P.cell.size();
    const auto W = std::size_t(P.width);
    std::vector<double> precon(n, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
        double e = P.diag[k];
        for (int m = 0; m < P.width; ++m) {
            const std::int32_t j = P.neighbours[k * W + std::size_t(m)];
            if (j < 0 || std::size_t(j) >= k) continue;
            const double wkj = P.link(k, m);
            const double pj2 = precon[std::size_t(j)] * precon[std::size_t(j)];
            double later = 0;  // the modification from j's other later neighbours
            for (int l = 0; l < P.width; ++l) {
                const std::int32_t o = P.neighbours[std::size_t(j) * W + std::size_t(l)];
                if (o >= 0 && o > j && std::size_t(o) != k) later += P.link(std::size_t(j), l);
            }
            e -= wkj * wkj * pj2 + tau * wkj * later * pj2;
        }
        if (e < sigma * P.diag[k]) e = P.diag[k];
        precon[k] = 1.0 / std::sqrt(e);
    }
    return precon;
}

/// z = M^-1 r with M = (L)(L^T) from mic0_factor.
inline void mic0_apply(const PoissonSystem& P, const std::vector<double>& precon, const std::vector<double>& r,
                       std::vector<double>& z) {
    const std::size_t n = P.cell.size();
    const auto W = std::size_t(P.width);
    std::vector<double>& q = z;  // forward pass in place
    for (std::size_t k = 0; k < n; ++k) {
        double t = r[k];
        for (int m = 0; m < P.width; ++m) {
            const std::int32_t j = P.neighbours[k * W + std::size_t(m)];
            if (j >= 0 && std::size_t(j) < k) t += P.link(k, m) * precon[std::size_t(j)] * q[std::size_t(j)];
        }
        q[k] = t * precon[k];
    }
    for (std::size_t k = n; k-- > 0;) {
        double t = q[k];
        for (int m = 0; m < P.width; ++m) {
            const std::int32_t j = P.neighbours[k * W + std::size_t(m)];
            if (j >= 0 && std::size_t(j) > k) t += P.link(k, m) * precon[k] * z[std::size_t(j)];
        }
        z[k] = t * precon[k];
    }
}

}  // namespace matpoint
