// SPDX-License-Identifier: MIT
// Tests of the training-scene sampler (docs/design.md §6): augmentations, procedural depth maps, the
// random focus, and SceneSampler's reproducibility, split and errors. All data are synthetic
// images written into a temporary folder by the tests.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace test_sampler {  // one namespace per file: the suite is built as a unity build

using test_helpers::max_abs_diff;

using namespace prodeb;

namespace {

Image ramp_image(std::size_t h, std::size_t w, std::uint32_t seed) {
    std::mt19937 g(seed);
    Image img(h, w);
    const double a = double(g() % 100) / 100.0, b = double(g() % 100) / 100.0;
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j)
            img(i, j) = static_cast<float>(0.5 + 0.25 * std::sin(0.3 * double(i) * (1 + a) + 0.2 * double(j) * (1 + b)) +
                                           0.2 * double(g() % 1000) / 1000.0);
    return img;
}

Image random_image(std::size_t h, std::size_t w, std::uint32_t seed) {
    std::mt19937 g(seed);
    Image img(h, w);
    for (std::size_t i = 0; i < img.size(); ++i) img[i] = static_cast<float>(g() % 1000);
    return img;
}

bool identical(const Image& a, const Image& b) {
    if (a.extent() != b.extent()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
        if (a[i] != b[i]) return false;
    return true;
}

bool same_sample(const SceneSample& a, const SceneSample& b) {
    return identical(a.target, b.target) && identical(a.depth, b.depth) && identical(a.observed, b.observed) && identical(a.sigma(), b.sigma()) &&
           identical(a.attenuation(), b.attenuation()) && a.focus == b.focus && a.blur_gain == b.blur_gain && a.noise_sigma == b.noise_sigma &&
           a.subsurface_fraction == b.subsurface_fraction && a.shift_y == b.shift_y && a.shift_x == b.shift_x && a.image_index == b.image_index &&
           a.depth_source == b.depth_source && a.blur_family == b.blur_family && a.blur.shape == b.blur.shape && a.synthetic == b.synthetic;
}

struct TempDir {
    std::filesystem::path path;
    explicit TempDir(const std::string& tag) {
        path = std::filesystem::temp_directory_path() / ("prodeb_test_" + tag + "_" + std::to_string(std::random_device{}()));
        std::filesystem::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path, ec);
    }
    std::filesystem::path sub(const std::string& name) const {
        std::filesystem::create_directories(path / name);
        return path / name;
    }
};

// A data set: 7 images (PNG/PGM of mixed sizes, one colour-free README), 5 depth maps (PNG, PFM).
struct DataSet {
    TempDir dir{"sampler"};
    std::string images, depths;
    DataSet() {
        images = dir.sub("images").string();
        depths = dir.sub("depths").string();
        const std::size_t sizes[7][2] = {{48, 40}, {40, 52}, {64, 64}, {45, 45}, {50, 70}, {41, 41}, {60, 44}};
        for (int k = 0; k < 7; ++k)
            write_image(images + "/img_" + std::to_string(k) + (k == 3 ? ".pgm" : ".png"), ramp_image(sizes[k][0], sizes[k][1], std::uint32_t(k)));
        std::ofstream(images + "/README.txt") << "not an image\n";
        std::filesystem::create_directories(images + "/subfolder.png");  // a folder, not a file
        for (int k = 0; k < 5; ++k) {
            SceneRng rng(100 + std::uint64_t(k));
            Image d = procedural_depth(depth_shapes[std::size_t(k)], {30 + 7 * std::size_t(k), 50}, rng);
            if (k == 4) {
                write_image(depths + "/depth_4.pfm", d);  // PFM: depth units as stored
            } else {
                for (std::size_t i = 0; i < d.size(); ++i) d[i] = std::round(d[i]) / 255.0f;
                write_image(depths + "/depth_" + std::to_string(k) + ".png", d);
            }
        }
    }
};

// One data set for the whole file (writing files is the slow part: writes are fsync'ed).
const DataSet& shared_data() {
    static const DataSet data;
    return data;
}

SamplerOptions small_options() {
    SamplerOptions o;
    o.crop = {32, 36};
    o.validation_every = 3;
    o.seed = 42;
    o.noise_max = 0.02;
    o.subsurface_probability = 0.5;
    o.misregistration_max = 0.5;
    return o;
}

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "no error";
}

struct ThreadCount {
    explicit ThreadCount(std::size_t n) : saved(num_threads()) { set_num_threads(n); }
    ~ThreadCount() { set_num_threads(saved); }
    std::size_t saved;
};

}  // namespace

TEST_CASE("augment: flips and quarter turns are exact permutations") {
    const Image x = random_image(7, 11, 1);
    CHECK(identical(flip_horizontal(flip_horizontal(x)), x));
    CHECK(identical(flip_vertical(flip_vertical(x)), x));
    CHECK_FALSE(identical(flip_horizontal(x), x));
    const Image r1 = rotate90(x, 1);
    CHECK(r1.extent() == Extent{11, 7});
    CHECK(r1(0, 0) == x(0, 10));  // counter-clockwise: the top-right corner comes to the top left
    CHECK(r1(10, 6) == x(6, 0));
    CHECK(identical(rotate90(rotate90(rotate90(rotate90(x, 1), 1), 1), 1), x));
    CHECK(identical(rotate90(r1, -1), x));
    CHECK(identical(rotate90(x, 2), flip_vertical(flip_horizontal(x))));
    CHECK(identical(rotate90(x, 3), rotate90(x, -1)));
    CHECK(identical(rotate90(x, 4), x));
    // A permutation keeps the multiset of values.
    auto sorted = [](const Image& im) { std::vector<float> v(im.data(), im.data() + im.size()); std::sort(v.begin(), v.end()); return v; };
    CHECK(sorted(rotate90(x, 1)) == sorted(x));
    CHECK(sorted(flip_horizontal(x)) == sorted(x));

    const Image c = crop(x, 2, 3, 4, 5);
    CHECK(c.extent() == Extent{4, 5});
    CHECK(c(0, 0) == x(2, 3));
    CHECK(c(3, 4) == x(5, 7));
    CHECK_THROWS_AS(crop(x, 4, 0, 4, 5), std::invalid_argument);
    CHECK_THROWS_AS(crop(x, 0, 7, 4, 5), std::invalid_argument);
}

TEST_CASE("augment: bilinear resampling") {
    const Image x = random_image(9, 13, 2);
    CHECK(identical(resample(x, 1.0, 1.0, 0, 0, 9, 13), x));
    CHECK(identical(crop(x, 1, 2, 3, 4), resample(x, 1.0, 1.0, 1, 2, 3, 4)));
    // A linear ramp stays linear (exact for bilinear) away from the clamped border.
    Image ramp(20, 30);
    for (std::size_t i = 0; i < 20; ++i)
        for (std::size_t j = 0; j < 30; ++j) ramp(i, j) = static_cast<float>(2.0 * double(i) + 3.0 * double(j));
    const Image up = resample(ramp, 2.0, 2.0, 0, 0, 40, 60);
    double err = 0.0;
    for (std::size_t i = 1; i < 39; ++i)
        for (std::size_t j = 1; j < 59; ++j) {
            const double yi = (double(i) + 0.5) / 2.0 - 0.5, xj = (double(j) + 0.5) / 2.0 - 0.5;
            err = std::max(err, std::fabs(double(up(i, j)) - (2.0 * yi + 3.0 * xj)));
        }
    CHECK(err < 1e-4);
    // Values stay within the input's range at any scale.
    for (double s : {0.37, 0.5, 1.7, 3.0}) {
        const Image r = resize(x, std::size_t(std::ceil(9 * s)), std::size_t(std::ceil(13 * s)));
        const auto [lo, hi] = std::minmax_element(r.data(), r.data() + r.size());
        const auto [xlo, xhi] = std::minmax_element(x.data(), x.data() + x.size());
        CHECK(*lo >= *xlo);
        CHECK(*hi <= *xhi);
    }
    CHECK_THROWS_AS(resample(x, 0.0, 1.0, 0, 0, 2, 2), std::invalid_argument);
}

TEST_CASE("depth sources: procedural depth maps are in [0, 255], span a random range and are smooth") {
    std::string summary;
    for (DepthShape shape : depth_shapes) {
        double worst = 0.0;
        for (const Extent e : {Extent{64, 64}, Extent{33, 70}, Extent{90, 41}}) {
            for (std::uint64_t seed = 0; seed < 12; ++seed) {
                SceneRng rng(seed * 7 + 1);
                const Image d = procedural_depth(shape, e, rng);
                REQUIRE(d.extent() == e);
                const auto [lo, hi] = std::minmax_element(d.data(), d.data() + d.size());
                CHECK(*lo >= 0.0f);
                CHECK(*hi <= 255.0f);
                CHECK(*hi - *lo >= 64.0f - 1e-3f);  // min_span
                // Bounded gradient: the largest step between neighbours, in units of 255/min(H, W).
                double step = 0.0;
                for (std::size_t i = 0; i < e.h; ++i)
                    for (std::size_t j = 0; j < e.w; ++j) {
                        if (j + 1 < e.w) step = std::max(step, double(std::fabs(d(i, j + 1) - d(i, j))));
                        if (i + 1 < e.h) step = std::max(step, double(std::fabs(d(i + 1, j) - d(i, j))));
                    }
                worst = std::max(worst, step / (255.0 / double(std::min(e.h, e.w))));
            }
        }
        summary += " " + std::string(to_string(shape)) + " " + std::to_string(worst).substr(0, 4);
        CHECK(worst < 12.0);
    }
    MESSAGE("largest neighbour step in units of 255/min(H,W):" << summary);
    // Reproducible from the seed, different between seeds.
    SceneRng a(5), b(5), c(6);
    CHECK(identical(procedural_depth(DepthShape::random_field, {20, 20}, a), procedural_depth(DepthShape::random_field, {20, 20}, b)));
    SceneRng a2(5);
    CHECK_FALSE(identical(procedural_depth(DepthShape::random_field, {20, 20}, a2), procedural_depth(DepthShape::random_field, {20, 20}, c)));
    // Every shape is drawn by random_procedural_depth.
    std::set<DepthShape> seen;
    SceneRng r(9);
    for (int k = 0; k < 60; ++k) {
        DepthShape s{};
        (void)random_procedural_depth({8, 8}, r, &s);
        seen.insert(s);
    }
    CHECK(seen.size() == depth_shapes.size());
}

TEST_CASE("depth sources: augmented crops and the random focus") {
    SceneRng g(3);
    const Image d = procedural_depth(DepthShape::sphere_cap, {40, 60}, g);
    const auto [dlo, dhi] = std::minmax_element(d.data(), d.data() + d.size());
    SceneRng rng(11);
    std::set<int> sizes;
    for (int k = 0; k < 40; ++k) {
        const Image c = augmented_depth_crop(d, {24, 50}, rng);  // 50 > 40: needs scaling up when turned
        CHECK(c.extent() == Extent{24, 50});
        const auto [lo, hi] = std::minmax_element(c.data(), c.data() + c.size());
        CHECK(*lo >= *dlo);
        CHECK(*hi <= *dhi);
        const double h = random_focus(c, rng);
        CHECK(h >= double(*lo));
        CHECK(h <= double(*hi));
    }
    // Without augmentation and at scale 1 the crop is a plain window.
    DepthAugmentOptions none;
    none.flips = none.rotations = false;
    none.scale_min = none.scale_max = 1.0;
    SceneRng r2(4);
    const Image c = augmented_depth_crop(d, {10, 12}, r2, none);
    bool is_window = false;
    for (std::size_t y = 0; y + 10 <= 40 && !is_window; ++y)
        for (std::size_t x = 0; x + 12 <= 60 && !is_window; ++x) is_window = identical(c, crop(d, y, x, 10, 12));
    CHECK(is_window);
    SceneRng r3(1);
    for (int k = 0; k < 20; ++k) {
        const double h = random_focus(d, r3, FocusRange::full_range);
        CHECK(h >= 0.0);
        CHECK(h <= 255.0);
    }
}

TEST_CASE("sampler: samples are reproducible, in range, and R is the scene applied to T") {
    const DataSet& data = shared_data();
    const SamplerOptions o = small_options();
    const SceneSampler s1(data.images, data.depths, o), s2(data.images, data.depths, o);
    CHECK(s1.image_files() == std::vector<std::string>{"img_0.png", "img_1.png", "img_3.pgm", "img_4.png", "img_6.png"});
    CHECK(s1.image_files(Split::validation) == std::vector<std::string>{"img_2.png", "img_5.png"});
    CHECK(s1.depth_files() == std::vector<std::string>{"depth_0.png", "depth_1.png", "depth_3.png", "depth_4.pfm"});
    CHECK(s1.depth_files(Split::validation) == std::vector<std::string>{"depth_2.png"});

    std::set<std::string> sources;
    for (std::uint64_t i = 0; i < 24; ++i) {
        const SceneSample a = s1.sample(i), b = s2.sample(i);
        CHECK(same_sample(a, b));
        CHECK_FALSE(same_sample(a, s1.sample(i + 1)));
        sources.insert(a.depth_source.substr(0, 11));
        REQUIRE(a.target.extent() == o.crop);
        REQUIRE(a.depth.extent() == o.crop);
        REQUIRE(a.observed.extent() == o.crop);
        const auto [tlo, thi] = std::minmax_element(a.target.data(), a.target.data() + a.target.size());
        CHECK(*tlo >= 0.0f);
        CHECK(*thi <= 1.0f);
        const auto [dlo, dhi] = std::minmax_element(a.depth.data(), a.depth.data() + a.depth.size());
        CHECK(*dlo >= 0.0f);
        CHECK(*dhi <= 255.0f);
        CHECK(a.focus >= double(*dlo));
        CHECK(a.focus <= double(*dhi));
        CHECK(a.noise_sigma >= 0.0);
        CHECK(a.noise_sigma <= 0.02);
        CHECK(std::fabs(a.shift_y) <= 0.5);
        CHECK(std::fabs(a.shift_x) <= 0.5);
        const auto [slo, shi] = std::minmax_element(a.sigma().data(), a.sigma().data() + a.sigma().size());
        CHECK(*slo >= 0.0f);
        CHECK(*shi <= 3.0f + 1e-5f);
        const auto [alo, ahi] = std::minmax_element(a.attenuation().data(), a.attenuation().data() + a.attenuation().size());
        CHECK(*alo >= float(1.0 / (1.15 * 1.15)) - 1e-6f);
        CHECK(*ahi <= 1.0f);
        CHECK(identical(a.sigma(), sigma_map_from_depth(a.depth, a.focus)));
        CHECK(identical(a.observed, a.scene.apply(a.target)));
        check_finite(a.observed, "observed");
        // The model F excludes misregistration and noise: with scattering off it is ForwardModel.
        if (a.subsurface_fraction == 0.0) CHECK(identical(a.scene.apply_model(a.target), ForwardModel(a.sigma(), a.attenuation()).apply(a.target)));
    }
    CHECK(sources.count("procedural:") == 1);
    CHECK(sources.size() >= 2);  // file depth maps too

    SamplerOptions other = o;
    other.seed = 43;
    const SceneSampler s3(data.images, data.depths, other);
    CHECK_FALSE(same_sample(s1.sample(0), s3.sample(0)));
    // The training and validation streams differ for the same index.
    CHECK_FALSE(same_sample(s1.sample(0), s1.sample(0, Split::validation)));
}

TEST_CASE("sampler: noise-free, unperturbed samples are F(T) exactly") {
    const DataSet& data = shared_data();
    SamplerOptions o = small_options();
    o.noise_max = 0.0;
    o.subsurface_probability = 0.0;
    o.misregistration_max = 0.0;
    const SceneSampler s(data.images, data.depths, o);
    for (std::uint64_t i = 0; i < 6; ++i) {
        const SceneSample a = s.sample(i);
        CHECK(a.scene.active_stages() == std::vector<std::string_view>{"defocus", "attenuation"});
        CHECK(identical(a.observed, forward_model_from_depth(a.depth, a.focus).apply(a.target)));
    }
}

TEST_CASE("sampler: blur families are drawn per sample, with their parameters, and F stays exact") {
    const DataSet& data = shared_data();
    SamplerOptions o = small_options();
    o.noise_max = 0.0;
    o.misregistration_max = 0.0;
    o.subsurface_probability = 0.0;
    const SceneSampler gauss_only(data.images, data.depths, o);
    o.blur_families = {BlurFamily::gauss, BlurFamily::pillbox, BlurFamily::anisotropic, BlurFamily::subsurface, BlurFamily::mixture};
    const SceneSampler mixed(data.images, data.depths, o), again(data.images, data.depths, o);
    std::set<BlurFamily> seen;
    for (std::uint64_t i = 0; i < 40; ++i) {
        const SceneSample a = mixed.sample(i), g = gauss_only.sample(i);
        CAPTURE(i);
        CHECK(same_sample(a, again.sample(i)));
        seen.insert(a.blur_family);
        // steps 1-8 are the default stream's: the same target, depth map and focus
        CHECK(identical(a.target, g.target));
        CHECK(identical(a.depth, g.depth));
        CHECK(a.focus == g.focus);
        const BlurShape& sh = a.scene.stage<Defocus>().options().shape;
        CHECK(sh == a.blur.shape);
        if (a.blur_family == BlurFamily::gauss) CHECK(sh.kind == BlurKind::gaussian);
        if (a.blur_family == BlurFamily::anisotropic) {
            CHECK(sh.kind == BlurKind::elliptical);
            CHECK(sh.aspect >= 0.3);
            CHECK(sh.aspect <= 1.0);
        }
        if (a.blur_family == BlurFamily::pillbox) CHECK(sh.kind == BlurKind::pillbox);
        if (a.blur_family == BlurFamily::subsurface) CHECK(a.subsurface_fraction >= 0.05);
        if (a.blur_family == BlurFamily::mixture) CHECK(sh.kind == BlurKind::mixture);
        CHECK(a.blur.subsurface.fraction == a.subsurface_fraction);
        // R = F(T) (no noise, no shift), F the family's: a ⊙ K(A T) with the shaped A
        SurfaceScene f = surface_scene(a.sigma(), a.attenuation(), a.blur);
        CHECK(max_abs_diff(a.observed, f.apply_model(a.target)) < 1e-6);
        if (a.blur_family == BlurFamily::gauss) CHECK(identical(a.observed, g.observed));
        else CHECK_FALSE(identical(a.observed, g.observed));
        // and its adjoint is exact
        const Image u = a.target;
        double lhs = 0.0, rhs = 0.0;
        const Image fu = a.scene.apply_model(a.target), ftu = a.scene.adjoint_model(u);
        for (std::size_t k = 0; k < u.size(); ++k) {
            lhs += double(fu[k]) * double(u[k]);
            rhs += double(a.target[k]) * double(ftu[k]);
        }
        CHECK(lhs == doctest::Approx(rhs).epsilon(1e-5));
    }
    CHECK(seen.size() == 5);
    o.blur_families.clear();
    CHECK_THROWS_AS(SceneSampler(data.images, data.depths, o), std::invalid_argument);
}

TEST_CASE("synthetic content: in [0, 1], reproducible, with hard edges") {
    for (std::uint64_t k = 0; k < 12; ++k) {
        SceneRng a = SceneRng::for_item(3, 0, k), b = SceneRng::for_item(3, 0, k);
        const Image x = synthetic_target({48, 40}, a), y = synthetic_target({48, 40}, b);
        CHECK(identical(x, y));
        const auto [lo, hi] = std::minmax_element(x.data(), x.data() + x.size());
        CHECK(*lo >= 0.0f);
        CHECK(*hi <= 1.0f);
        CHECK(*hi - *lo > 0.05f);  // not flat
    }
    // Over a few targets, some neighbouring pixels differ by more than half the range: hard edges.
    double largest_step = 0.0;
    for (std::uint64_t k = 0; k < 6; ++k) {
        SceneRng r = SceneRng::for_item(9, 0, k);
        const Image x = synthetic_target({64, 64}, r);
        for (std::size_t i = 0; i < 64; ++i)
            for (std::size_t j = 1; j < 64; ++j) largest_step = std::max(largest_step, double(std::fabs(x(i, j) - x(i, j - 1))));
    }
    CHECK(largest_step > 0.5);
}

TEST_CASE("sampler: target augmentation (synthetic, rotations, gamma, contrast) draws from its own stream") {
    const DataSet& data = shared_data();
    SamplerOptions o = small_options();
    o.crop = {32, 32};  // square: rotations apply
    o.noise_max = 0.0;
    o.misregistration_max = 0.0;
    o.subsurface_probability = 0.0;
    const SceneSampler plain(data.images, data.depths, o);
    o.synthetic_probability = 0.4;
    o.target_rotations = true;
    o.gamma_min = 0.5;
    o.gamma_max = 2.0;
    o.contrast_min = 0.6;
    const SceneSampler aug(data.images, data.depths, o), again(data.images, data.depths, o);
    std::size_t synthetic = 0, changed = 0;
    for (std::uint64_t i = 0; i < 30; ++i) {
        const SceneSample a = aug.sample(i), p = plain.sample(i);
        CHECK(same_sample(a, again.sample(i)));
        synthetic += a.synthetic;
        changed += !identical(a.target, p.target);
        // everything but the target is the plain sample's
        CHECK(identical(a.depth, p.depth));
        CHECK(a.focus == p.focus);
        const auto [lo, hi] = std::minmax_element(a.target.data(), a.target.data() + a.target.size());
        CHECK(*lo >= 0.0f);
        CHECK(*hi <= 1.0f + 1e-6f);
        // and R is F of the augmented target
        CHECK(identical(a.observed, a.scene.apply(a.target)));
    }
    CHECK(synthetic >= 4);
    CHECK(synthetic <= 22);
    CHECK(changed >= 28);
    SamplerOptions bad = o;
    bad.gamma_min = 0.0;
    CHECK_THROWS_AS(SceneSampler(data.images, data.depths, bad), std::invalid_argument);
    bad = o;
    bad.synthetic_probability = 1.5;
    CHECK_THROWS_AS(SceneSampler(data.images, data.depths, bad), std::invalid_argument);
}

TEST_CASE("sampler: a batch drawn in parallel equals samples drawn serially") {
    const DataSet& data = shared_data();
    const SceneSampler s(data.images, data.depths, small_options());
    std::vector<SceneSample> serial;
    {
        ThreadCount one(1);
        for (std::uint64_t i = 5; i < 13; ++i) serial.push_back(s.sample(i));
    }
    ThreadCount two(2);
    const std::vector<SceneSample> par = s.batch(5, 8);
    REQUIRE(par.size() == serial.size());
    for (std::size_t k = 0; k < par.size(); ++k) CHECK(same_sample(par[k], serial[k]));
}

TEST_CASE("sampler: the validation split is fixed and disjoint from training") {
    const DataSet& data = shared_data();
    SamplerOptions o = small_options();
    o.procedural_probability = 0.0;
    const SceneSampler s(data.images, data.depths, o);
    std::set<std::string> train(s.image_files().begin(), s.image_files().end()), val;
    for (const auto& n : s.image_files(Split::validation)) {
        CHECK(train.count(n) == 0);
        val.insert(n);
    }
    CHECK(train.size() + val.size() == 7);
    // Validation samples use validation images and depth maps only.
    for (std::uint64_t i = 0; i < 10; ++i) {
        const SceneSample v = s.sample(i, Split::validation);
        CHECK(v.image_index < s.image_files(Split::validation).size());
        CHECK(v.depth_source == "depth_2.png");
        bool from_val_image = false;
        for (std::size_t k = 0; k < s.image_files(Split::validation).size(); ++k) {
            const Image& img = s.image(k, Split::validation);
            for (std::size_t y = 0; y + 32 <= img.height() && !from_val_image; ++y)
                for (std::size_t x = 0; x + 36 <= img.width() && !from_val_image; ++x) {
                    const Image c = crop(img, y, x, 32, 36);
                    from_val_image = identical(c, v.target) || identical(flip_horizontal(c), v.target);
                }
        }
        CHECK(from_val_image);
        const SceneSample t = s.sample(i);
        CHECK(t.depth_source != "depth_2.png");
    }
    // No hold-out: everything is training; the validation split is then empty and says so.
    o.validation_every = 0;
    const SceneSampler all(data.images, data.depths, o);
    CHECK(all.image_files().size() == 7);
    CHECK(all.image_files(Split::validation).empty());
    CHECK(error_of([&] { (void)all.sample(0, Split::validation); }).find("validation split has no images") != std::string::npos);
}

TEST_CASE("sampler: clear errors for missing or empty folders and unreadable files") {
    const DataSet& data = shared_data();
    const SamplerOptions o = small_options();
    const TempDir tmp("sampler_errors");
    const std::string missing = (tmp.path / "nowhere").string();
    CHECK(error_of([&] { SceneSampler s(missing, data.depths, o); }).find("nowhere") != std::string::npos);
    CHECK(error_of([&] { SceneSampler s(data.images, missing, o); }).find("does not exist") != std::string::npos);
    const std::string empty = tmp.sub("empty").string();
    std::ofstream(empty + "/notes.txt") << "x";
    CHECK(error_of([&] { SceneSampler s(empty, data.depths, o); }).find("has no image files") != std::string::npos);
    CHECK_THROWS_AS(SceneSampler(data.images, "", o), std::runtime_error);  // file depths wanted

    const std::string bad = tmp.sub("bad").string();
    write_image(bad + "/a.png", ramp_image(40, 40, 1));
    std::ofstream(bad + "/broken.png", std::ios::binary) << "\x89PNG\r\n\x1a\n garbage";
    CHECK(error_of([&] { SceneSampler s(bad, data.depths, o); }).find("broken.png") != std::string::npos);

    const std::string small = tmp.sub("small").string();
    write_image(small + "/tiny.png", ramp_image(20, 60, 1));
    const std::string m = error_of([&] { SceneSampler s(small, data.depths, o); });
    CHECK(m.find("tiny.png") != std::string::npos);
    CHECK(m.find("smaller than the crop") != std::string::npos);

    const std::string deep = tmp.sub("deep").string();
    write_image(deep + "/far.pfm", Image(20, 20, 300.0f));
    CHECK(error_of([&] { SceneSampler s(data.images, deep, o); }).find("far.pfm") != std::string::npos);

    SamplerOptions bad_o = o;
    bad_o.noise_min = 0.5;
    bad_o.noise_max = 0.1;
    CHECK_THROWS_AS(SceneSampler(data.images, data.depths, bad_o), std::invalid_argument);
    bad_o = o;
    bad_o.procedural_probability = 1.5;
    CHECK_THROWS_AS(SceneSampler(data.images, data.depths, bad_o), std::invalid_argument);
    bad_o = o;
    bad_o.crop = {0, 10};
    CHECK_THROWS_AS(SceneSampler(data.images, data.depths, bad_o), std::invalid_argument);

    // Procedural depth maps only: no depth folder needed.
    SamplerOptions proc = o;
    proc.procedural_probability = 1.0;
    const SceneSampler p(data.images, "", proc);
    CHECK(p.sample(3).depth_source.rfind("procedural:", 0) == 0);
}
}  // namespace test_sampler
