// The software renderer: coverage of the image by known shapes, one distinct colour per material,
// depth order, shading and PNG round trip.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

#include "../output_helpers.h"
#include "matpoint/core/errors.h"
#include "matpoint/io/cache_scene.h"
#include "matpoint/render/splat_renderer.h"

using namespace matpoint;
namespace fs = std::filesystem;

namespace {

/// Index of the palette colour (0..9) whose chromaticity is closest to the pixel's, or -1 for a
/// grey pixel (background, domain, ground: chroma below 40 of 255).
int palette_index(const std::array<std::uint8_t, 3>& c) {
    const int hi = std::max({c[0], c[1], c[2]}), lo = std::min({c[0], c[1], c[2]});
    if (hi - lo < 40) return -1;
    const double s = double(c[0]) + c[1] + c[2];
    int best = -1;
    double best_d = 1e9;
    for (int k = 0; k < 10; ++k) {
        const auto p = palette_color(k);
        const double ps = p[0] + p[1] + p[2];
        double d = 0;
        for (int a = 0; a < 3; ++a) d += std::pow(c[std::size_t(a)] / s - p[std::size_t(a)] / ps, 2);
        if (d < best_d) best_d = d, best = k;
    }
    return best;
}

std::vector<int> count_by_palette(const Image& img) {
    std::vector<int> n(10, 0);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const int k = palette_index(img.pixel(x, y));
            if (k >= 0) ++n[std::size_t(k)];
        }
    return n;
}

const char* scene_2d = R"({"dim": 2, "domain": {"min": [0, 0], "max": [1, 1]}, "gravity": [0, -9.81], "frame_rate": 10,
  "bodies": [{"name": "left", "material": {"name": "jelly", "model": "neo_hookean", "density": 1000}},
             {"name": "right", "material": {"name": "water", "model": "volumetric_fluid", "density": 1000}}]})";

}  // namespace

TEST_CASE("render 2D: each material covers its area in pixels, in its own colour", "[render][2d]") {
    // Two boxes of 0.3 x 0.2 and 0.4 x 0.4 m sampled at h = 0.01; the image maps the domain with a
    // 4% margin: 200 / 1.08 pixels per metre. The discs (radius 0.72 h) extend each box by 0.22 h
    // per side; drawn with one sample per pixel (no blended rim), the pixels whose centres the discs
    // cover match that area to the rim's width: 1.85 pixels per h, under 2% of either box.
    ParticleSet<double, 2> p;
    test::add_lattice<2>(p, {0.1, 0.1}, {0.4, 0.3}, 0.01, 1000, 0, 0, [](const auto&) { return true; });
    test::add_lattice<2>(p, {0.5, 0.1}, {0.9, 0.5}, 0.01, 1000, 1, 1, [](const auto&) { return true; });
    const fs::path dir = fs::temp_directory_path() / "matpoint_test_render_2d";
    const std::string h5 = test::write_cache<2>(dir, {p}, scene_2d, {"jelly", "water"}, {"left", "right"});
    const CacheScene scene = read_cache_scene(dir.string());
    RenderSettings s;
    s.width = s.height = 200;
    s.supersample = 1;
    const Image img = render_frame(read_frame(h5, 0), scene, s);
    const std::vector<int> n = count_by_palette(img);
    const double px_per_m = 200 / 1.08, e = 2 * 0.22 * 0.01;
    const double area0 = (0.3 + e) * (0.2 + e) * px_per_m * px_per_m, area1 = (0.4 + e) * (0.4 + e) * px_per_m * px_per_m;
    CHECK(std::abs(n[0] - area0) / area0 < 0.03);
    CHECK(std::abs(n[1] - area1) / area1 < 0.03);
    int others = 0;
    for (int k = 2; k < 10; ++k) others += n[std::size_t(k)];
    CHECK(others == 0);  // no third colour: the shading keeps the hue
    // The boxes sit where the domain mapping puts them: the centre of the first is material 0.
    const int cx = int((0.25 - 0.5) * px_per_m + 100), cy = int(100 - (0.2 - 0.5) * px_per_m);
    CHECK(palette_index(img.pixel(cx, cy)) == 0);
    CHECK(palette_index(img.pixel(5, 5)) == -1);  // outside the domain: background

    // Colour by body: the same split (one body per material here).
    s.color_by = ColorBy::body;
    CHECK(count_by_palette(render_frame(read_frame(h5, 0), scene, s)) == n);
}

TEST_CASE("render 3D: a ball covers its projected disc and hides the ball behind it", "[render][3d]") {
    // Ball of radius R = 0.1 m (h = 0.01) at the domain's centre, seen from distance d = 0.8 m along
    // +z by a look-at camera with a 35 degree vertical field: its silhouette is a disc of radius
    // f tan(asin(R'/d)) pixels, f = (H/2) / tan(17.5 deg), R' = R + 0.1 h (splat radius 0.6 h
    // about the outermost centres, about R - h/2 from the middle). A second ball of another
    // material, 0.25 m further and offset by 0.1 m in x and y, is partly behind the first.
    const double R = 0.1, h = 0.01, d = 0.8;
    const Vec<double, 3> front = Vec<double, 3>::Constant(0.5), back(0.6, 0.6, 0.25);
    ParticleSet<double, 3> p;
    test::add_lattice<3>(p, front.array() - R, front.array() + R, h, 1000, 1, 0,
                         [&](const Vec<double, 3>& x) { return (x - front).norm() < R; });
    test::add_lattice<3>(p, back.array() - R, back.array() + R, h, 1000, 0, 1,
                         [&](const Vec<double, 3>& x) { return (x - back).norm() < R; });
    const fs::path dir = fs::temp_directory_path() / "matpoint_test_render_3d";
    const char* scene_json = R"({"dim": 3, "domain": {"min": [0, 0, 0], "max": [1, 1, 1]}, "gravity": [0, -9.81, 0],
      "bodies": [{"name": "a", "material": {"name": "water", "model": "volumetric_fluid", "density": 1000}},
                 {"name": "b", "material": {"name": "jelly", "model": "neo_hookean", "density": 1000}}]})";
    const std::string h5 = test::write_cache<3>(dir, {p}, scene_json, {"jelly", "water"}, {"a", "b"});
    const CacheScene scene = read_cache_scene(dir.string());
    RenderSettings s;
    s.width = s.height = 240;
    s.camera = parse_camera("0.5,0.5,1.3,0.5,0.5,0.5");
    const Image img = render_frame(read_frame(h5, 0), scene, s);
    const double f = 120 / std::tan(17.5 * M_PI / 180);
    const double rho = f * std::tan(std::asin((R + 0.1 * h) / d));
    const double expected = M_PI * rho * rho;
    const std::vector<int> n = count_by_palette(img);
    CHECK(std::abs(n[1] - expected) / expected < 0.04);
    // Depth: the back ball's centre projects 0.1 f / 1.05 = 36 px up and right, outside the front
    // disc (47 px); the point half-way is inside both discs and shows the front ball.
    const int off = int(std::lround(0.1 * f / 1.05));
    CHECK(palette_index(img.pixel(120 + off, 120 - off)) == 0);
    CHECK(palette_index(img.pixel(120 + off / 2, 120 - off / 2)) == 1);
    const double back_disc = M_PI * std::pow(f * std::tan(std::asin((R + 0.1 * h) / 1.05)), 2);
    CHECK(n[0] < 0.8 * back_disc);  // partly hidden
    CHECK(n[0] > 0.3 * back_disc);

    // The automatic camera frames the domain: the front ball is drawn whole, near the image centre.
    s.camera = CameraSpec{};
    const Image automatic = render_frame(read_frame(h5, 0), scene, s);
    double sx = 0, sy = 0;
    int count = 0;
    for (int y = 0; y < automatic.height; ++y)
        for (int x = 0; x < automatic.width; ++x)
            if (palette_index(automatic.pixel(x, y)) == 1) sx += x, sy += y, ++count;
    REQUIRE(count > 100);
    CHECK(std::abs(sx / count - 120) < 24);
    CHECK(std::abs(sy / count - 120) < 24);
}

TEST_CASE("render: PNG round trip and input errors", "[render][io]") {
    Image img;
    img.width = 17;
    img.height = 9;
    img.rgb.resize(3 * 17 * 9);
    for (std::size_t k = 0; k < img.rgb.size(); ++k) img.rgb[k] = std::uint8_t(k * 7 % 256);
    const std::string path = (fs::temp_directory_path() / "matpoint_test_roundtrip.png").string();
    write_png(img, path, {{"Comment", "round trip"}});
    const Image back = read_png(path);
    CHECK(back.width == 17);
    CHECK(back.height == 9);
    CHECK(back.rgb == img.rgb);
    CHECK_THROWS_AS(parse_color_by("velocity"), InputError);
    CHECK_THROWS_AS(parse_camera("1,2,3"), InputError);
    CHECK_THROWS_AS(parse_camera("10,95"), InputError);
    CHECK(select_frames("", 5) == std::vector<int>{0, 1, 2, 3, 4});
    CHECK(select_frames("-1", 5) == std::vector<int>{4});
    CHECK(select_frames("1:3", 5) == std::vector<int>{1, 2, 3});
    CHECK(select_frames(":1", 5) == std::vector<int>{0, 1});
    CHECK_THROWS_AS(select_frames("3:9", 5), InputError);
    CHECK_THROWS_AS(select_frames("3:1", 5), InputError);
    CHECK_THROWS_AS(select_frames("x", 5), InputError);
    // A:B:S, the stride a user asks for with --frames 6:24:6.
    CHECK(select_frames("6:24:6", 30) == std::vector<int>{6, 12, 18, 24});
    CHECK(select_frames("1:4:2", 5) == std::vector<int>{1, 3});
    CHECK(select_frames("::2", 5) == std::vector<int>{0, 2, 4});
    CHECK(select_frames("-3::1", 5) == std::vector<int>{2, 3, 4});
    CHECK_THROWS_AS(select_frames("0:4:0", 5), InputError);
    CHECK_THROWS_AS(select_frames("0:4:", 5), InputError);
    CHECK_THROWS_AS(select_frames("0:4:x", 5), InputError);
    CHECK_THROWS_AS(select_frames("0:4:-1", 5), InputError);
}
