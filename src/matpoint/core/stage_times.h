#pragma once
/// Wall-clock seconds per stage, summed over steps (what `matpoint bench` prints per particle).
#include <chrono>

namespace matpoint {

struct StageTimes {
    double sort = 0;       ///< grid rebuild: particle keys, sort, block activation (MAC: cells, labels)
    double p2g = 0;        ///< including the stress of each particle
    double grid = 0;       ///< grid update (MAC: forces, viscosity, pressure, volume correction)
    double g2p = 0;
    double particles = 0;  ///< particle update (MAC: advection)
    double g2p_update = 0;  ///< G2P and the particle update fused in one pass (MPM steps)
    double g2p2g = 0;       ///< the same pass with the next step's P2G in it (solvers/g2p2g.h)
    double total() const { return sort + p2g + grid + g2p + particles + g2p_update + g2p2g; }
};

/// Adds the seconds from its construction to its destruction to `into`.
struct StageTimer {
    double& into;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    explicit StageTimer(double& s) : into(s) {}
    StageTimer(const StageTimer&) = delete;
    StageTimer& operator=(const StageTimer&) = delete;
    ~StageTimer() { into += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};

}  // namespace matpoint
