// `matpoint render` and `matpoint export`: pictures and other tools' formats from a particle cache.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>

#include <tbb/parallel_for.h>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/export/exports.h"
#include "matpoint/io/cache_scene.h"
#include "matpoint/render/splat_renderer.h"
#include "run_command.h"

namespace matpoint::app {

namespace fs = std::filesystem;

const char* const render_help =
    "usage: matpoint render DIR --out FOLDER [--frames A:B[:S]] [--color-by material|body|speed|J|plastic]\n"
    "                       [--camera auto|AZ,EL|EX,EY,EZ,TX,TY,TZ] [--size WxH] [--range LO:HI]\n"
    "                       [--video FILE.mp4] [--threads N]\n"
    "Draws frames of DIR/particles.h5 as FOLDER/frame_NNNNNN.png: particles as shaded sphere splats with\n"
    "depth over a ground plane with their shadows, the camera framing the domain (auto: azimuth 35, elevation\n"
    "25 degrees; AZ,EL in degrees; or an eye and a target in metres); 2D caches are drawn flat. --frames A:B\n"
    "is inclusive, either side may be left out, negative counts from the end (-1: the last frame; default all);\n"
    "A:B:S takes every S-th frame from A (6:24:6: frames 6, 12, 18, 24).\n"
    "Speed [m/s] and J are coloured over LO:HI (default: 0 to the largest speed, or 1 -+ the largest |J - 1|,\n"
    "over the frames drawn). --size defaults to 960x540. --video encodes the frames with ffmpeg (H.264) at\n"
    "the scene's frame rate.\n";

const char* const export_help =
    "usage: matpoint export DIR --format ply|vtk|vdb|obj --out FOLDER [--frames A:B[:S]] [--particles fluid|all]\n"
    "                       [--smooth N] [--voxel F] [--threads N]\n"
    "Writes frames of DIR/particles.h5 for other tools:\n"
    "  ply  FOLDER/frame_NNNNNN.ply  binary point clouds (x y z, vx vy vz, mass, J, material, body, id)\n"
    "  vtk  FOLDER/frame_NNNNNN.vtp  and FOLDER/particles.pvd, the time series for ParaView\n"
    "  vdb  FOLDER/frame_NNNNNN.vdb  narrow-band level set \"surface\" of the fluid particles (3D caches)\n"
    "  obj  FOLDER/frame_NNNNNN.obj  the triangle mesh of that surface\n"
    "The surface is the half contour of the particles' volume fraction (cubic kernel, support twice the\n"
    "particle spacing), rebuilt as a signed-distance band, smoothed by N mean-curvature steps (default 1)\n"
    "on voxels of F times the spacing (default 0.5). --particles all meshes every particle (default:\n"
    "those of fluid materials, or all where the scene has none). --frames as for render: A:B inclusive,\n"
    "A:B:S every S-th frame from A, negative from the end.\n";

namespace {

struct OutputOptions {
    std::string dir, out, frames, video, format = "";
    ColorBy color_by = ColorBy::material;
    CameraSpec camera;
    int width = 960, height = 540, threads = 0, smooth = 1;
    double voxel = 0.5;
    bool has_range = false, all_particles = false, particles_given = false;
    double range_lo = 0, range_hi = 1;
};

int parse_int(const std::string& flag, const std::string& v, int lo, int hi) {
    char* end = nullptr;
    const long n = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || !end || *end || n < lo || n > hi)
        throw InputError(flag + ": expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + v);
    return int(n);
}

double parse_double(const std::string& flag, const std::string& v) {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || !end || *end || !std::isfinite(x)) throw InputError(flag + ": expected a number, got " + v);
    return x;
}

OutputOptions parse_output_options(const std::vector<std::string>& args, bool render) {
    OutputOptions o;
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> const std::string& {
            if (i + 1 >= args.size()) throw InputError(a + ": missing value");
            return args[++i];
        };
        if (a == "--out") {
            o.out = value();
        } else if (a == "--frames") {
            o.frames = value();
        } else if (a == "--threads") {
            o.threads = parse_int(a, value(), 1, 4096);
        } else if (render && a == "--color-by") {
            o.color_by = parse_color_by(value());
        } else if (render && a == "--camera") {
            o.camera = parse_camera(value());
        } else if (render && a == "--size") {
            const std::string& v = value();
            const std::size_t x = v.find('x');
            if (x == std::string::npos) throw InputError("--size: expected WxH, e.g. 960x540, got " + v);
            o.width = parse_int("--size", v.substr(0, x), min_canvas_side, max_canvas_side);
            o.height = parse_int("--size", v.substr(x + 1), min_canvas_side, max_canvas_side);
        } else if (render && a == "--range") {
            const std::string& v = value();
            const std::size_t c = v.find(':');
            if (c == std::string::npos) throw InputError("--range: expected LO:HI, got " + v);
            o.range_lo = parse_double("--range", v.substr(0, c));
            o.range_hi = parse_double("--range", v.substr(c + 1));
            if (!(o.range_hi > o.range_lo)) throw InputError("--range: expected LO < HI, got " + v);
            o.has_range = true;
        } else if (render && a == "--video") {
            o.video = value();
        } else if (!render && a == "--format") {
            o.format = value();
            if (o.format != "ply" && o.format != "vtk" && o.format != "vdb" && o.format != "obj")
                throw InputError("--format: unknown \"" + o.format + "\" (known: ply, vtk, vdb, obj)");
        } else if (!render && a == "--particles") {
            const std::string& v = value();
            if (v != "fluid" && v != "all") throw InputError("--particles: expected fluid or all, got " + v);
            o.all_particles = v == "all";
            o.particles_given = true;
        } else if (!render && a == "--smooth") {
            o.smooth = parse_int(a, value(), 0, 100);
        } else if (!render && a == "--voxel") {
            o.voxel = parse_double(a, value());
            if (!(o.voxel > 0.05 && o.voxel <= 2)) throw InputError("--voxel: expected a value in (0.05, 2], got " + args[i]);
        } else if (!a.empty() && a[0] == '-') {
            throw InputError(std::string(render ? "render" : "export") + ": unknown option " + a);
        } else if (o.dir.empty()) {
            o.dir = a;
        } else {
            throw InputError("unexpected argument " + a);
        }
    }
    const char* cmd = render ? "render" : "export";
    if (o.dir.empty()) throw InputError(std::string(cmd) + ": expected the run's folder DIR (or its particles.h5)");
    if (o.out.empty()) throw InputError(std::string(cmd) + ": expected --out FOLDER");
    if (!render && o.format.empty()) throw InputError("export: expected --format ply|vtk|vdb|obj");
    return o;
}

void create_folder(const std::string& out) {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw IoError(out + ": cannot create folder: " + ec.message());
}

std::string frame_file(const std::string& out, int index, const char* ext) {
    char name[64];
    std::snprintf(name, sizeof name, "frame_%06d.%s", index, ext);
    return (fs::path(out) / name).string();
}

/// The cache's frames are read one at a time (HDF5 is not built thread-safe on Debian); the work
/// on each runs in parallel.
struct FrameReader {
    std::string path;
    std::mutex lock;
    FrameData read(int index) {
        std::lock_guard<std::mutex> g(lock);
        return read_frame(path, index);
    }
};

/// An executable named `name` on $PATH.
bool on_path(const std::string& name) {
    const char* path = std::getenv("PATH");
    if (!path) return false;
    std::string p(path), dir;
    std::size_t start = 0;
    while (start <= p.size()) {
        const std::size_t end = std::min(p.find(':', start), p.size());
        dir = p.substr(start, end - start);
        if (!dir.empty() && access((fs::path(dir) / name).c_str(), X_OK) == 0) return true;
        start = end + 1;
    }
    return false;
}

/// Runs argv without a shell; returns the exit status (or -1).
int spawn(const std::vector<std::string>& argv) {
    const pid_t pid = fork();
    if (pid < 0) return -1;
    if (pid == 0) {
        std::vector<char*> a;
        for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
        a.push_back(nullptr);
        execvp(a[0], a.data());
        _exit(127);
    }
    int status = 0;
    if (waitpid(pid, &status, 0) < 0) return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// The colour map's range for speed, J and the plastic state: --range, or one range over the
/// frames drawn, so that a colour means the same value in every frame.
void colour_range(const OutputOptions& o, const CacheScene& scene, const std::vector<int>& frames, FrameReader& reader,
                  RenderSettings& settings) {
    if (o.has_range) {
        settings.range_lo = o.range_lo;
        settings.range_hi = o.range_hi;
    } else if (o.color_by == ColorBy::plastic) {
        // The plastic state's range over the frames drawn (J_p of snow, the plastic strain of von Mises, ...).
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        for (int k : frames) {
            const FrameData f = reader.read(k);
            for (double v : f.plastic)
                if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
        }
        if (!(lo <= hi)) throw InputError(scene.path + ": --color-by plastic: the cache holds no plastic state (no plastic model keeps one)");
        settings.range_lo = lo;
        settings.range_hi = std::max(hi, lo + 1e-6);
    } else if (o.color_by == ColorBy::speed || o.color_by == ColorBy::J) {
        // One range for the whole sequence, so that a colour means the same value in every frame.
        double top = 0;
        for (int k : frames) {
            const FrameData f = reader.read(k);
            for (std::size_t i = 0; i < f.n; ++i) {
                if (o.color_by == ColorBy::J) {
                    if (std::isfinite(f.J[i])) top = std::max(top, std::abs(f.J[i] - 1));
                    continue;
                }
                double s2 = 0;
                for (int a = 0; a < f.dim; ++a) s2 += f.velocity[i * std::size_t(f.dim) + std::size_t(a)] *
                                                      f.velocity[i * std::size_t(f.dim) + std::size_t(a)];
                if (std::isfinite(s2)) top = std::max(top, std::sqrt(s2));
            }
        }
        if (o.color_by == ColorBy::J) {
            top = std::max(top, 1e-3);
            settings.range_lo = 1 - top;
            settings.range_hi = 1 + top;
        } else {
            settings.range_lo = 0;
            settings.range_hi = std::max(top, 1e-6);
        }
    }
}

}  // namespace

int render_command(const std::vector<std::string>& args) {
    const OutputOptions o = parse_output_options(args, true);
    const auto limit = thread_limit(o.threads);
    // Before the cache is read: a missing ffmpeg is bad input however the folder looks.
    if (!o.video.empty() && !on_path("ffmpeg"))
        throw InputError("--video: ffmpeg is not installed (apt-get install ffmpeg; scripts/run installs it)");
    const CacheScene scene = read_cache_scene(o.dir);
    const std::vector<int> frames = select_frames(o.frames, scene.frames);
    create_folder(o.out);
    const auto t0 = std::chrono::steady_clock::now();
    FrameReader reader{scene.path, {}};

    RenderSettings settings;
    settings.width = o.width;
    settings.height = o.height;
    settings.color_by = o.color_by;
    settings.camera = o.camera;
    colour_range(o, scene, frames, reader, settings);
    const std::string range_text = o.color_by == ColorBy::material || o.color_by == ColorBy::body
                                       ? std::string()
                                       : format_number(settings.range_lo) + ":" + format_number(settings.range_hi);

    tbb::parallel_for(std::size_t(0), frames.size(), [&](std::size_t k) {
        const FrameData f = reader.read(frames[k]);
        const Image img = render_frame(f, scene, settings);
        std::vector<std::pair<std::string, std::string>> text = {
            {"Software", "matpoint render"},
            {"Source", scene.path + " frame " + std::to_string(frames[k])},
            {"Comment", "t = " + format_number(f.time) + " s, " + std::to_string(f.n) + " particles, color by " +
                            color_by_name(o.color_by) + (range_text.empty() ? "" : " over " + range_text)}};
        write_png(img, frame_file(o.out, frames[k], "png"), text);
    });
    std::printf("rendered %zu frame%s of %s (%s, %dx%d) in %s s%s\n", frames.size(), frames.size() == 1 ? "" : "s",
                scene.path.c_str(), color_by_name(o.color_by), o.width, o.height, format_number(seconds_since(t0)).c_str(),
                range_text.empty() ? "" : (", colour range " + range_text).c_str());
    std::printf("last: %s\n", frame_file(o.out, frames.back(), "png").c_str());
    if (!o.video.empty()) {
        const std::vector<std::string> argv = {
            "ffmpeg", "-y", "-loglevel", "error", "-framerate", format_number(scene.frame_rate), "-start_number",
            std::to_string(frames.front()), "-i", (fs::path(o.out) / "frame_%06d.png").string(), "-frames:v",
            std::to_string(frames.size()), "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt",
            "yuv420p", o.video};
        const int rc = spawn(argv);
        if (rc != 0)
            throw IoError(o.video + ": ffmpeg failed (exit " + std::to_string(rc) + "); the PNG frames are in " + o.out);
        std::printf("video: %s (%zu frames at %s per second)\n", o.video.c_str(), frames.size(),
                    format_number(scene.frame_rate).c_str());
    }
    return 0;
}

int export_command(const std::vector<std::string>& args) {
    OutputOptions o = parse_output_options(args, false);
    const auto limit = thread_limit(o.threads);
    const CacheScene scene = read_cache_scene(o.dir);
    const std::vector<int> frames = select_frames(o.frames, scene.frames);
    const bool surface = o.format == "vdb" || o.format == "obj";
    if (surface && scene.dim != 3)
        throw InputError(scene.path + ": a 2D cache has no surface to export (--format vdb and obj need 3D; use ply or vtk)");
    if (surface && !o.particles_given) {
        // Fluid particles where the scene has any, else every particle.
        const bool any_fluid = std::any_of(scene.materials.begin(), scene.materials.end(),
                                           [](const CacheMaterial& m) { return m.fluid(); });
        o.all_particles = !any_fluid;
    }
    create_folder(o.out);
    const auto t0 = std::chrono::steady_clock::now();
    FrameReader reader{scene.path, {}};
    std::vector<double> times(frames.size());
    std::vector<SurfaceSummary> summaries(frames.size());
    const char* ext = o.format == "vtk" ? "vtp" : o.format.c_str();
    SurfaceSettings ss;
    ss.all_particles = o.all_particles;
    ss.smooth = o.smooth;
    ss.voxel = o.voxel;
    // Surfaces parallelise inside each frame (OpenVDB); point clouds across frames.
    auto one = [&](std::size_t k) {
        const FrameData f = reader.read(frames[k]);
        times[k] = f.time;
        const std::string path = frame_file(o.out, frames[k], ext);
        if (o.format == "ply") write_ply(f, scene, path);
        else if (o.format == "vtk") write_vtp(f, scene, path);
        else if (o.format == "vdb") summaries[k] = write_surface(f, scene, ss, path, "");
        else summaries[k] = write_surface(f, scene, ss, "", path);
    };
    if (surface)
        for (std::size_t k = 0; k < frames.size(); ++k) one(k);
    else
        tbb::parallel_for(std::size_t(0), frames.size(), one);
    if (o.format == "vtk") {
        std::vector<std::pair<double, std::string>> series;
        for (std::size_t k = 0; k < frames.size(); ++k)
            series.emplace_back(times[k], fs::path(frame_file(o.out, frames[k], ext)).filename().string());
        write_pvd(series, (fs::path(o.out) / "particles.pvd").string());
    }
    std::uintmax_t bytes = 0;
    for (int k : frames) {
        std::error_code ec;
        const auto b = fs::file_size(frame_file(o.out, k, ext), ec);
        if (!ec) bytes += b;
    }
    std::printf("exported %zu frame%s of %s as %s to %s: %s MiB in %s s\n", frames.size(), frames.size() == 1 ? "" : "s",
                scene.path.c_str(), o.format.c_str(), o.out.c_str(), format_number(double(bytes) / 1048576.0).c_str(),
                format_number(seconds_since(t0)).c_str());
    if (surface)
        std::printf("surface of %zu %s particles (last frame), voxel %s m, %zu active voxels, %d smoothing step%s\n",
                    summaries.back().particles, o.all_particles ? "" : "fluid",
                    format_number(summaries.back().voxel_size).c_str(), summaries.back().active_voxels, o.smooth,
                    o.smooth == 1 ? "" : "s");
    if (o.format == "vtk") std::printf("series: %s\n", (fs::path(o.out) / "particles.pvd").string().c_str());
    return 0;
}

}  // namespace matpoint::app
