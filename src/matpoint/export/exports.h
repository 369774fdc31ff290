#pragma once
/// Particle caches to the formats other tools read:
/// - PLY point clouds (binary little-endian; x y z, vx vy vz, mass, J, material, body, id), which
///   Blender and Houdini import; 2D caches get z = 0;
/// - VTK XML PolyData (.vtp, one vertex cell per particle, raw appended binary) per frame and a
///   .pvd series for ParaView;
/// - OpenVDB narrow-band level sets (.vdb) of the fluid particles, and OBJ meshes of their surface.
///
/// The fluid surface is the 1/2 contour of the particles' volume fraction
///   phi(x) = sum_p V_p W(|x - x_p| / h),   V_p = m_p / density,
/// with the cubic B-spline kernel W of support 2h [Monaghan 1992] and h the particles' spacing
/// V^(1/3): phi is about 1 inside the fluid and falls to 1/2 at its boundary, half a spacing beyond
/// the outermost particles, so the surface encloses the particles' own volume. The contour becomes
/// a signed-distance narrow band (openvdb::tools::levelSetRebuild), optionally smoothed by mean-
/// curvature flow (LevelSetFilter), and meshed by openvdb::tools::volumeToMesh.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "matpoint/geometry/mesh.h"
#include "matpoint/io/cache_scene.h"
#include "matpoint/io/particle_cache.h"

namespace matpoint {

/// Each writer writes to a temporary name and renames it, so a file is complete or absent.
/// Throws IoError.
void write_ply(const FrameData& f, const CacheScene& scene, const std::string& path);
void write_vtp(const FrameData& f, const CacheScene& scene, const std::string& path);
/// The ParaView series: (time [s], file name relative to the .pvd) per frame.
void write_pvd(const std::vector<std::pair<double, std::string>>& frames, const std::string& path);

struct SurfaceSettings {
    bool all_particles = false;  ///< false: the particles of fluid materials only
    double voxel = 0.5;          ///< voxel size / particle spacing
    int smooth = 1;              ///< mean-curvature smoothing iterations (0: none)
    double half_width = 3;       ///< narrow band half width [voxels]
};

/// Which rows of f are meshed: fluid materials' particles, or all with settings.all_particles.
std::vector<std::size_t> surface_particles(const FrameData& f, const CacheScene& scene, bool all_particles);

struct SurfaceSummary {
    std::size_t particles = 0;     ///< particles rasterised
    std::size_t active_voxels = 0; ///< of the narrow band
    double voxel_size = 0;         ///< [m]
};

/// Writes the level set of the selected particles of a 3D frame as a .vdb (one FloatGrid named
/// "surface", class level set) and, where obj_path is not empty, its surface as an OBJ mesh of
/// outward-facing triangles. Throws InputError for a 2D frame (OpenVDB grids are 3D) and IoError.
SurfaceSummary write_surface(const FrameData& f, const CacheScene& scene, const SurfaceSettings& s,
                             const std::string& vdb_path, const std::string& obj_path);

/// Reads the level set "surface" of a .vdb written by write_surface back and meshes its zero
/// contour (outward-facing triangles). Throws IoError.
TriangleMesh read_vdb_surface(const std::string& vdb_path);

}  // namespace matpoint
