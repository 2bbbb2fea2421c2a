// SPDX-License-Identifier: MIT
// Colour (docs/design.md §8): Y/Cb/Cr round trips, the mixing matrix (inverse, singular and
// ill-conditioned matrices refused), the colour driver's modes against plain per-plane code, stiff
// cases (an all-zero channel, saturated colours), colour metrics (CIEDE2000 against Sharma et al.'s
// published pairs), and colour files read back as colour.
#include <doctest/doctest.h>

#include "prodeb/prodeb.hpp"
#include "prodeb/report.hpp"
#include "image_test_helpers.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>

namespace test_colour {  // one namespace per file: the suite is built as a unity build

using test_helpers::max_abs_diff;
using test_helpers::random_image;

namespace {

prodeb::RgbImage random_rgb(std::size_t h, std::size_t w, std::uint32_t seed) {
    return {random_image(h, w, seed), random_image(h, w, seed + 1), random_image(h, w, seed + 2)};
}

// A smooth-ish scene: σ grows left to right, attenuation 1.
prodeb::ForwardModel ramp_model(std::size_t h, std::size_t w, double sigma_max, double scale) {
    prodeb::Image sigma(h, w), atten(h, w, 1.0f);
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x) sigma(y, x) = static_cast<float>(scale * sigma_max * static_cast<double>(x) / static_cast<double>(w - 1));
    return prodeb::ForwardModel(sigma, atten);
}

// Identity "method": P = the target plane (so the driver's colour arithmetic can be checked exactly).
struct Echo {
    prodeb::Image operator()(const prodeb::Image& t, const prodeb::Image*, double) const { return t; }
};

}  // namespace

TEST_CASE("YCbCr: round trip, grey has zero chroma, luma is the grey reader's") {
    const prodeb::RgbImage rgb = random_rgb(9, 13, 7);
    const prodeb::YCbCrImage ycc = prodeb::to_ycbcr(rgb);
    const prodeb::RgbImage back = prodeb::from_ycbcr(ycc);
    for (std::size_t k = 0; k < 3; ++k) CHECK(max_abs_diff(back[k], rgb[k]) < 1e-6);
    CHECK(max_abs_diff(prodeb::luma_of(rgb), ycc[0]) == 0.0);
    const prodeb::RgbImage grey = prodeb::grey_to_rgb(random_image(5, 6, 3));
    CHECK(prodeb::is_grey(grey));
    CHECK_FALSE(prodeb::is_grey(rgb));
    const prodeb::YCbCrImage gycc = prodeb::to_ycbcr(grey);
    CHECK(max_abs_diff(gycc[0], grey[0]) < 1e-7);
    for (std::size_t c = 1; c < 3; ++c)
        for (std::size_t i = 0; i < gycc[c].size(); ++i) CHECK(std::abs(gycc[c][i]) < 1e-7f);
    // Pure primaries: Y is the Rec. 601 weight.
    prodeb::RgbImage red{prodeb::Image(1, 1, 1.0f), prodeb::Image(1, 1), prodeb::Image(1, 1)};
    CHECK(prodeb::luma_of(red)[0] == doctest::Approx(0.299).epsilon(1e-7));
    CHECK(prodeb::to_ycbcr(red)[2][0] == doctest::Approx(0.5).epsilon(1e-7));  // Cr of pure red: (1 − 0.299)/1.402
    prodeb::RgbImage mismatched{prodeb::Image(2, 2), prodeb::Image(2, 3), prodeb::Image(2, 2)};
    CHECK_THROWS_WITH_AS(prodeb::luma_of(mismatched), doctest::Contains("R vs G plane"), std::invalid_argument);
}

TEST_CASE("ColourMixing: inverse, identity, refused matrices") {
    const prodeb::ColourMixing id;
    CHECK(id.is_identity());
    CHECK(id.condition() == 1.0);
    const std::array<double, 9> m{0.9, 0.08, 0.02, 0.05, 0.85, 0.1, 0.01, 0.12, 0.87};
    const prodeb::ColourMixing mix(m);
    CHECK_FALSE(mix.is_identity());
    for (std::size_t r = 0; r < 3; ++r)
        for (std::size_t c = 0; c < 3; ++c) {
            double s = 0.0;
            for (std::size_t k = 0; k < 3; ++k) s += m[3 * r + k] * mix.inverse()[3 * k + c];
            CHECK(s == doctest::Approx(r == c ? 1.0 : 0.0).epsilon(1e-12));
        }
    const prodeb::RgbImage x = random_rgb(4, 5, 11);
    const prodeb::RgbImage y = mix.apply(x);
    CHECK(y[1](2, 3) == doctest::Approx(0.05 * x[0](2, 3) + 0.85 * x[1](2, 3) + 0.1 * x[2](2, 3)).epsilon(1e-6));
    const prodeb::RgbImage back = mix.undo(y);
    for (std::size_t k = 0; k < 3; ++k) CHECK(max_abs_diff(back[k], x[k]) < 1e-5);
    // Singular: two equal rows; and a scaled-down singular matrix (the test is relative to scale).
    CHECK_THROWS_WITH_AS(prodeb::ColourMixing({1, 0, 0, 1, 0, 0, 0, 0, 1}), doctest::Contains("singular"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(prodeb::ColourMixing({1e-9, 2e-9, 0, 2e-9, 4e-9, 0, 0, 0, 1e-9}), doctest::Contains("singular"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(prodeb::ColourMixing({0, 0, 0, 0, 0, 0, 0, 0, 0}), doctest::Contains("singular"), std::invalid_argument);
    // A well-scaled but tiny matrix is fine (1e-3·I has condition 1).
    CHECK(prodeb::ColourMixing({1e-3, 0, 0, 0, 1e-3, 0, 0, 0, 1e-3}).condition() == doctest::Approx(1.0));
    // Nearly singular: condition above 1e6.
    CHECK_THROWS_WITH_AS(prodeb::ColourMixing({1, 1, 0, 1, 1 + 1e-8, 0, 0, 0, 1}), doctest::Contains("ill-conditioned"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(prodeb::ColourMixing({1, 0, 0, 0, std::nan(""), 0, 0, 0, 1}), doctest::Contains("entry 5 is not finite"),
                         std::invalid_argument);
}

TEST_CASE("compensate_colour: per-channel and luma arithmetic, grey mode") {
    const prodeb::RgbImage t = random_rgb(12, 14, 21);
    const prodeb::ColourMixing mix({0.9, 0.08, 0.02, 0.05, 0.85, 0.1, 0.01, 0.12, 0.87});
    prodeb::ColourSetup setup;
    setup.mixing = mix;
    // Per channel with an echoing method: P = M⁻¹T, so M·P = T (for a target inside the gamut: M·x, x ≥ 0).
    const prodeb::RgbImage t_in = mix.apply(t);
    const prodeb::ColourResult pc = prodeb::compensate_colour(prodeb::ColourMode::per_channel, t_in, nullptr, setup, 0.75, Echo{});
    const prodeb::RgbImage seen = mix.apply(pc.projector);
    for (std::size_t k = 0; k < 3; ++k) CHECK(max_abs_diff(seen[k], t_in[k]) < 1e-5);
    CHECK(pc.clamped == 0);
    CHECK(pc.out_of_gamut == 0);
    // A saturated red is outside this M's gamut: M⁻¹ (1,0,0) = (1.11, -0.07, 0.01)-ish, R above 1 and
    // G below 0: clipped into [0,1], counted.
    prodeb::RgbImage red{prodeb::Image(12, 14, 1.0f), prodeb::Image(12, 14, 0.0f), prodeb::Image(12, 14, 0.0f)};
    const prodeb::ColourResult rr = prodeb::compensate_colour(prodeb::ColourMode::per_channel, red, nullptr, setup, 0.75, Echo{});
    std::size_t outside = 0;
    for (std::size_t k = 0; k < 3; ++k) outside += (mix.inverse()[3 * k] < 0.0 || mix.inverse()[3 * k] > 1.0) ? 12 * 14 : 0;
    CHECK(outside >= 2 * 12 * 14);
    CHECK(rr.out_of_gamut == outside);
    for (std::size_t k = 0; k < 3; ++k)
        for (std::size_t i = 0; i < rr.projector[k].size(); ++i)
            CHECK(rr.projector[k][i] == doctest::Approx(std::clamp(mix.inverse()[3 * k], 0.0, 1.0)).epsilon(1e-6));
    // The method receives each channel's blur scale, and the observation's unmixed plane.
    setup.blur_scale = {1.0, 1.5, 2.0};
    const prodeb::RgbImage r = random_rgb(12, 14, 31);
    std::array<double, 3> scales{};
    std::size_t calls = 0;
    const prodeb::RgbImage o = mix.undo(mix.undo(r));  // R is the capture of T: O = M⁻¹(M⁻¹R) (see the header)
    (void)prodeb::compensate_colour(prodeb::ColourMode::per_channel, t, &r, setup, 0.75,
                                    [&](const prodeb::Image& plane, const prodeb::Image* obs, double s) {
                                        REQUIRE(obs != nullptr);
                                        CHECK(max_abs_diff(*obs, o[calls]) == 0.0);
                                        scales[calls++] = s;
                                        return plane;
                                    });
    CHECK(calls == 3);
    CHECK(scales == std::array<double, 3>{1.0, 1.5, 2.0});
    // Luma: one call with s_Y; with an echo and S = 1 the picture comes back (values stay in range).
    calls = 0;
    double sy = 0;
    setup.mixing = prodeb::ColourMixing();
    const prodeb::ColourResult lu = prodeb::compensate_colour(prodeb::ColourMode::luma, t, nullptr, setup, 1.0,
                                                              [&](const prodeb::Image& plane, const prodeb::Image*, double s) {
                                                                  ++calls;
                                                                  sy = s;
                                                                  return plane;
                                                              });
    CHECK(calls == 1);
    CHECK(sy == doctest::Approx(0.299 * 1.0 + 0.587 * 1.5 + 0.114 * 2.0));
    for (std::size_t k = 0; k < 3; ++k) CHECK(max_abs_diff(lu.projector[k], t[k]) < 1e-5);
    // Luma with S = 0.5 and P_Y = 0.5·Y: P = 0.5·T exactly (up to rounding), the chroma scaled with it.
    const prodeb::ColourResult half = prodeb::compensate_colour(prodeb::ColourMode::luma, t, nullptr, prodeb::ColourSetup{}, 0.5,
                                                                [](const prodeb::Image& plane, const prodeb::Image*, double) {
                                                                    return prodeb::scaled_target(plane, 0.5);
                                                                });
    for (std::size_t k = 0; k < 3; ++k) CHECK(max_abs_diff(half.projector[k], prodeb::scaled_target(t[k], 0.5)) < 1e-6);
    // Grey: the luma through the method, three equal planes; mixing refused there.
    const prodeb::ColourResult g = prodeb::compensate_colour(prodeb::ColourMode::grey, t, nullptr, prodeb::ColourSetup{}, 0.75, Echo{});
    CHECK(prodeb::is_grey(g.projector));
    CHECK(max_abs_diff(g.projector[0], prodeb::luma_of(t)) == 0.0);
    CHECK_THROWS_WITH_AS(prodeb::compensate_colour(prodeb::ColourMode::grey, t, nullptr, setup, 0.75, Echo{}), doctest::Contains("need colour mode"),
                         std::invalid_argument);
    prodeb::ColourSetup bad;
    bad.blur_scale = {1.0, -0.5, 1.0};
    CHECK_THROWS_WITH_AS(prodeb::compensate_colour(prodeb::ColourMode::per_channel, t, nullptr, bad, 0.75, Echo{}), doctest::Contains("channel G"),
                         std::invalid_argument);
    bad.blur_scale = {1.0, 1.0, std::nan("")};
    CHECK_THROWS_AS(prodeb::compensate_colour(prodeb::ColourMode::per_channel, t, nullptr, bad, 0.75, Echo{}), std::invalid_argument);
}

TEST_CASE("compensate_colour: with equal channel blurs the network's observation is F U_k exactly") {
    const std::size_t h = 20, w = 24;
    const prodeb::ColourMixing mix({0.9, 0.08, 0.02, 0.05, 0.85, 0.1, 0.01, 0.12, 0.87});
    prodeb::ColourSetup setup;
    setup.mixing = mix;
    const prodeb::ForwardModel F = ramp_model(h, w, 2.5, 1.0);
    auto project = [&](const prodeb::Image& x, double) { return F.apply(x); };
    const prodeb::RgbImage t = mix.apply(random_rgb(h, w, 61));  // inside the gamut: U = M⁻¹T is not clipped
    const prodeb::RgbImage r = prodeb::project_colour(t, setup, project);  // the capture of T projected
    const prodeb::RgbImage u = mix.undo(t);
    for (prodeb::ColourMode mode : {prodeb::ColourMode::per_channel, prodeb::ColourMode::luma}) {
        std::size_t k = 0;
        (void)prodeb::compensate_colour(mode, t, &r, setup, 0.75, [&](const prodeb::Image& plane, const prodeb::Image* obs, double) {
            // What the method is given must be the observation of what it is asked to compensate.
            CHECK(max_abs_diff(*obs, F.apply(plane)) < 1e-5);
            if (mode == prodeb::ColourMode::per_channel) CHECK(max_abs_diff(plane, u[k]) < 1e-6);
            ++k;
            return plane;
        });
    }
}

TEST_CASE("compensate_colour with Zhang-Nayar: per channel equals three grey runs; stiff colours") {
    const std::size_t h = 24, w = 28;
    const double S = 0.75;
    prodeb::ColourSetup setup;
    setup.blur_scale = {0.5, 1.0, 1.8};  // chromatic defocus
    auto zn = [&](const prodeb::Image& plane, const prodeb::Image*, double s) {
        return prodeb::zhang_nayar(prodeb::scaled_target(plane, S), ramp_model(h, w, 3.0, s)).projector;
    };
    // Saturated colours and an all-zero channel: red/yellow blocks, G = 0 in the left half.
    prodeb::RgbImage t{prodeb::Image(h, w), prodeb::Image(h, w), prodeb::Image(h, w)};
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x) {
            t[0](y, x) = (y / 6 + x / 7) % 2 ? 1.0f : 0.0f;
            t[1](y, x) = x < w / 2 ? 0.0f : ((y / 4) % 2 ? 1.0f : 0.2f);
            t[2](y, x) = 0.0f;  // all zero
        }
    const prodeb::ColourResult pc = prodeb::compensate_colour(prodeb::ColourMode::per_channel, t, nullptr, setup, S, zn);
    for (std::size_t k = 0; k < 3; ++k) {
        const prodeb::Image grey = zn(t[k], nullptr, setup.blur_scale[k]);
        CHECK(max_abs_diff(pc.projector[k], grey) == 0.0);
        prodeb::check_finite(pc.projector[k], "P");
    }
    for (std::size_t i = 0; i < pc.projector[2].size(); ++i) CHECK(pc.projector[2][i] == 0.0f);  // nothing to show in B
    // What the camera sees is closer to S·T than the uncompensated projection of T.
    auto project = [&](const prodeb::Image& x, double s) { return ramp_model(h, w, 3.0, s).apply(x); };
    const prodeb::RgbImage ts{prodeb::scaled_target(t[0], S), prodeb::scaled_target(t[1], S), prodeb::scaled_target(t[2], S)};
    const double compensated = prodeb::psnr_rgb(prodeb::project_colour(pc.projector, setup, project), ts);
    const double uncompensated = prodeb::psnr_rgb(prodeb::project_colour(ts, setup, project), ts);
    CHECK(compensated > uncompensated + 1.0);
    // Luma mode on saturated colours: chroma around P_Y leaves [0,1], the clamped values are counted.
    const prodeb::ColourResult lu = prodeb::compensate_colour(prodeb::ColourMode::luma, t, nullptr, setup, S, zn);
    CHECK(lu.clamped > 0);
    for (const prodeb::Image& p : lu.projector)
        for (std::size_t i = 0; i < p.size(); ++i) CHECK((p[i] >= 0.0f && p[i] <= 1.0f));
}

TEST_CASE("Colour metrics: pooled PSNR, mean SSIM, CIEDE2000 against published pairs") {
    prodeb::RgbImage a{prodeb::Image(16, 16, 0.5f), prodeb::Image(16, 16, 0.5f), prodeb::Image(16, 16, 0.5f)};
    prodeb::RgbImage b = a;
    b[0].fill(0.6f);  // an error in R only: the pooled MSE is a third of R's
    const double mse_r = prodeb::mse(a[0], b[0]);
    CHECK(prodeb::psnr_rgb(a, b) == doctest::Approx(10.0 * std::log10(3.0 / mse_r)).epsilon(1e-12));
    CHECK(std::isinf(prodeb::psnr_rgb(a, a)));
    const prodeb::RgbImage x = random_rgb(20, 20, 5), y = random_rgb(20, 20, 50);
    CHECK(prodeb::ssim_rgb(x, y) == doctest::Approx((prodeb::ssim(x[0], y[0]) + prodeb::ssim(x[1], y[1]) + prodeb::ssim(x[2], y[2])) / 3.0));
    // Sharma, Wu and Dalal (2005), Table 1: pairs 1, 7, 17 and 25.
    struct Pair {
        prodeb::Lab a, b;
        double de;
    };
    const Pair pairs[] = {{{50.0, 2.6772, -79.7751}, {50.0, 0.0, -82.7485}, 2.0425},
                          {{50.0, 0.0, 0.0}, {50.0, -1.0, 2.0}, 2.3669},
                          {{50.0, 2.5, 0.0}, {73.0, 25.0, -18.0}, 27.1492},
                          {{60.2574, -34.0099, 36.2677}, {60.4626, -34.1751, 39.4387}, 1.2644},
                          // pairs 9 and 16: the hue branches (|h1 − h2| > 180°, a zero-chroma hue)
                          {{50.0, 2.4900, -0.0010}, {50.0, -2.4900, 0.0009}, 7.1792},
                          {{50.0, 2.5000, 0.0}, {50.0, 0.0, -2.5000}, 4.3065}};
    for (const Pair& p : pairs) {
        CHECK(prodeb::ciede2000(p.a, p.b) == doctest::Approx(p.de).epsilon(1e-4));
        CHECK(prodeb::ciede2000(p.b, p.a) == doctest::Approx(p.de).epsilon(1e-4));  // symmetric
    }
    const prodeb::Lab red = prodeb::srgb_to_lab(1, 0, 0);  // the usual sRGB red: (53.24, 80.09, 67.20)
    CHECK(red.l == doctest::Approx(53.24).epsilon(1e-3));
    CHECK(red.a == doctest::Approx(80.09).epsilon(1e-3));
    CHECK(red.b == doctest::Approx(67.20).epsilon(1e-3));
    const prodeb::Lab white = prodeb::srgb_to_lab(1, 1, 1);
    CHECK(white.l == doctest::Approx(100.0).epsilon(1e-4));
    CHECK(std::abs(white.a) < 0.01);
    CHECK(std::abs(white.b) < 0.01);
    CHECK(prodeb::srgb_to_lab(0, 0, 0).l == doctest::Approx(0.0));
    CHECK(prodeb::delta_e_mean(x, x) == 0.0);
    CHECK(prodeb::delta_e_mean(x, y) > 1.0);
    prodeb::RgbImage nan = x;
    nan[1](3, 4) = std::nanf("");
    CHECK_THROWS_AS(prodeb::delta_e_mean(x, nan), std::domain_error);
}

TEST_CASE("Colour files: read as colour, written and read back, grey files told apart") {
    const std::filesystem::path dir =
        std::filesystem::temp_directory_path() / (std::string("prodeb_test_colour_") + std::to_string(std::random_device{}()));
    std::filesystem::create_directories(dir);
    const prodeb::RgbImage x = random_rgb(7, 9, 77);
    for (const std::string ext : {".png", ".ppm", ".pfm"}) {
        const std::string path = (dir / (std::string("c") + ext)).string();  // not "c" + ext: GCC 12 -Wrestrict misfires on it
        prodeb::write_image_rgb(path, x);
        const prodeb::ImagePlanes back = prodeb::read_image_planes(path);
        CHECK(back.colour);
        const double tol = ext == ".png" ? 0.5 / 255 + 1e-6 : ext == ".ppm" ? 0.5 / 65535 + 1e-7 : 0.0;
        for (std::size_t k = 0; k < 3; ++k) CHECK(max_abs_diff(back.rgb[k], x[k]) <= tol);
    }
    prodeb::write_image((dir / "g.png").string(), x[0]);
    const prodeb::ImagePlanes grey = prodeb::read_image_planes((dir / "g.png").string());
    CHECK_FALSE(grey.colour);
    CHECK(prodeb::is_grey(grey.rgb));
    std::filesystem::remove_all(dir);
}

TEST_CASE("Colour modes: names") {
    for (prodeb::ColourMode m : prodeb::all_colour_modes) CHECK(prodeb::parse_colour_mode(prodeb::to_string(m)) == m);
    CHECK_THROWS_WITH_AS(prodeb::parse_colour_mode("rgb"), doctest::Contains("unknown colour mode 'rgb' (grey, luma, per-channel)"),
                         std::invalid_argument);
}

TEST_CASE("Bitmap font and labelled montage") {
    // Every glyph is its own (no two alike), and unknown characters become a box, not nothing.
    for (std::size_t i = 0; i < prodeb::report::font_detail::glyphs.size(); ++i)
        for (std::size_t j = i + 1; j < prodeb::report::font_detail::glyphs.size(); ++j)
            CHECK(std::string(prodeb::report::font_detail::glyphs[i].rows) != prodeb::report::font_detail::glyphs[j].rows);
    for (const auto& g : prodeb::report::font_detail::glyphs) CHECK(std::string(g.rows).size() == 7 * 6 - 1);
    CHECK(prodeb::report::font_has('a'));
    CHECK_FALSE(prodeb::report::font_has('~'));
    prodeb::Image img(10, 20, 0.0f);
    prodeb::report::draw_text(img, 1, 1, "1", 1.0f);
    // '1': row 0 "..#.." → pixel (1, 1 + 2) lit, (1, 1) not.
    CHECK(img(1, 3) == 1.0f);
    CHECK(img(1, 1) == 0.0f);
    prodeb::report::draw_text(img, 5, 15, "WWW", 1.0f);  // cut off at the edges, no out-of-bounds write
    CHECK(prodeb::report::text_width("abc", 2) == 36);

    const prodeb::Image a(16, 12, 0.25f), b(16, 12, 0.75f);
    const prodeb::Image m = prodeb::report::labelled_montage({&a, &b}, {{"ZN 10", "PSNR 30.1"}, {"X"}});
    CHECK(m.height() == 16 + 4 + 2 * prodeb::report::cell_height);
    CHECK(m.width() == 2 * 12 + 1);
    CHECK(m(0, 0) == 0.25f);
    CHECK(m(0, 13) == 0.75f);
    CHECK(m(0, 12) == 1.0f);  // separator
    std::size_t lit_left = 0, lit_right = 0;
    for (std::size_t y = 16; y < m.height(); ++y)
        for (std::size_t x = 0; x < m.width(); ++x) (x < 12 ? lit_left : x > 12 ? lit_right : lit_left) += m(y, x) == 1.0f && x != 12;
    CHECK(lit_left > lit_right);  // two lines of text against one letter
    CHECK(lit_right > 0);
    CHECK_THROWS_AS(prodeb::report::labelled_montage({&a, &b}, {{"only one"}}), std::invalid_argument);
    const prodeb::RgbImage ca{a, b, a};
    const prodeb::RgbImage cm = prodeb::report::labelled_montage_rgb({&ca, &ca}, {{"A"}, {"B"}});
    CHECK(cm[1](0, 0) == 0.75f);
    CHECK(cm[0](0, 0) == 0.25f);
}

TEST_CASE("evaluate_colour: modes against each other on a small scene set") {
    namespace ev = prodeb::eval;
    const std::size_t n = 32;
    std::vector<ev::NamedImage> targets, depths;
    prodeb::RgbImage t = random_rgb(n, n, 91);
    for (std::size_t k = 0; k < 3; ++k)  // smooth it a little: a photograph, not noise
        t[k] = prodeb::ForwardModel(prodeb::Image(n, n, 1.0f), prodeb::Image(n, n, 1.0f)).apply(t[k]);
    targets.push_back({"t", prodeb::luma_of(t)});
    depths = ev::procedural_depths(1, n, 3);
    depths.resize(1);
    ev::SceneSet set = ev::make_scene_set(targets, depths, ev::FocusChoice::median_only());
    ev::ColourEvalOptions o;
    o.modes = {prodeb::ColourMode::luma, prodeb::ColourMode::per_channel, prodeb::ColourMode::grey};
    const std::vector<ev::MethodSpec> methods = ev::parse_method_list("none,zhang-nayar", {});
    CHECK_THROWS_WITH_AS(ev::evaluate_colour(set, methods, {}, o), doctest::Contains("no colour targets"), std::invalid_argument);
    set.colour_targets.push_back(t);
    const ev::ColourEvalResult r = ev::evaluate_colour(set, methods, {}, o);
    REQUIRE(r.rows.size() == 6);
    const ev::ColourRow &none_pc = r.rows[1], &zn_luma = r.rows[3], &zn_pc = r.rows[4], &zn_grey = r.rows[5];
    CHECK(zn_pc.method == methods[1].name);
    CHECK(zn_pc.mode == prodeb::ColourMode::per_channel);
    CHECK(zn_pc.psnr > none_pc.psnr);
    CHECK(zn_pc.psnr > zn_grey.psnr + 3.0);  // a grey P cannot show colour
    CHECK(zn_grey.delta_e > zn_pc.delta_e);
    CHECK(zn_luma.out_of_gamut_percent == 0.0);  // no mixing: nothing clipped for the gamut
    const std::string table = prodeb::report::format_colour_table(r);
    CHECK(table.find("per-channel - luma") != std::string::npos);
    CHECK(table.find("grey - luma") != std::string::npos);
    const std::string csv = prodeb::report::format_colour_csv(r);
    CHECK(csv.rfind("method,colour,psnr,ssim,delta_e00,ms,clamped_percent,out_of_gamut_percent\n", 0) == 0);
    CHECK(std::count(csv.begin(), csv.end(), '\n') == 7);
}

}  // namespace test_colour
