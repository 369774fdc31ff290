#pragma once
/// stats.csv: one row per written frame.
/// Columns: frame,time,steps,dt_min,dt_max,wall_seconds,particles,mass,momentum_x,momentum_y[,momentum_z],
/// kinetic_energy, then angular_momentum (2D) or angular_momentum_x,_y,_z (3D), then for projection
/// fluids (0 otherwise) pressure_iterations, pressure_residual (the worst step of the frame: CG
/// iterations and relative divergence), viscosity_iterations, fluid_volume [m^dim] and
/// solves_at_limit (linear solves of the frame that stopped at their iteration limit).
/// Units: s, s, -, s, s, s (simulation time spent on the frame), -, kg, kg m/s, J, kg m^2/s.
#include <fstream>
#include <string>
#include <vector>

namespace matpoint {

class StatsWriter {
public:
    StatsWriter(const std::string& path, int dim);
    /// Continues an existing file (resume): the header and the rows of frames 0..keep-1 stay,
    /// later rows go (rewritten beside and renamed, so the file is never half-written).
    StatsWriter(const std::string& path, int dim, int keep);
    /// values in column order after `frame`.
    void write_row(int frame, const std::vector<double>& values);
    static std::vector<std::string> columns(int dim);

private:
    std::string m_path;
    std::ofstream m_out;
};

}  // namespace matpoint
