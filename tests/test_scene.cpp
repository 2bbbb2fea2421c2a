// SPDX-License-Identifier: MIT
// Tests of scenes as types (docs/design.md §3): every stage against a plain reference, adjoint dot-product
// tests of the linear stages and of composed scenes, identity skipping, noise statistics, the
// equivalence Scene<Defocus, Attenuation> == ForwardModel, and the CLI's scene-option helper.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"

#include "../tools/scene_args.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace test_scene {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {

using test_helpers::max_abs_diff;
using test_helpers::random_image;
using test_helpers::uniform01;

// A smooth depth map in [0, 255] (a tilted, gently curved surface).
Image test_depth(std::size_t h, std::size_t w) {
    Image d(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j)
            d(i, j) = static_cast<float>(std::clamp(20.0 + 200.0 * double(j) / double(w) + 30.0 * std::sin(0.2 * double(i)), 0.0, 255.0));
    return d;
}

double dot(const Image& a, const Image& b) {
    REQUIRE(a.extent() == b.extent());
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += double(a[i]) * double(b[i]);
    return s;
}

bool identical(const Image& a, const Image& b) {
    if (a.extent() != b.extent()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
        if (a[i] != b[i]) return false;
    return true;
}

double rel_err(double a, double b) { return std::fabs(a - b) / std::max({std::fabs(a), std::fabs(b), 1e-30}); }

// <op x, u> against <x, opᵀ u> for random x, u (the adjoint dot-product test).
template <class Fwd, class Adj>
double adjoint_error(Extent e, Fwd fwd, Adj adj, std::uint32_t seed) {
    const Image x = random_image(e.h, e.w, seed), u = random_image(e.h, e.w, seed + 1, -1.0f, 1.0f);
    return rel_err(dot(fwd(x), u), dot(x, adj(u)));
}

// docs/design.md §3 scatter form in double: source y with s = σ(y) sends x(y)·g(di)g(dj)/Z(y) to y+(di,dj).
std::vector<double> reference_blur(const Image& sigma, const Image& x) {
    const long H = long(sigma.height()), W = long(sigma.width());
    std::vector<double> out(sigma.size(), 0.0);
    for (long i = 0; i < H; ++i)
        for (long j = 0; j < W; ++j) {
            const double s = sigma(std::size_t(i), std::size_t(j));
            const double v = x(std::size_t(i), std::size_t(j));
            if (s == 0.0) { out[std::size_t(i * W + j)] += v; continue; }
            const long r = long(std::ceil(3.0 * s));
            double z = 0.0;
            for (long di = -r; di <= r; ++di)
                for (long dj = -r; dj <= r; ++dj)
                    if (i + di >= 0 && i + di < H && j + dj >= 0 && j + dj < W) z += std::exp(-(di * di + dj * dj) / (2 * s * s));
            for (long di = -r; di <= r; ++di)
                for (long dj = -r; dj <= r; ++dj)
                    if (i + di >= 0 && i + di < H && j + dj >= 0 && j + dj < W)
                        out[std::size_t((i + di) * W + j + dj)] += v * std::exp(-(di * di + dj * dj) / (2 * s * s)) / z;
        }
    return out;
}

// The subsurface kernel (1−f)δ + f Σ wm Gm in scatter form with per-lobe in-image normalisation,
// straight from the definition (2-D loops, double).
std::vector<double> reference_subsurface(const SubsurfaceParams& p, const Image& x) {
    const long H = long(x.height()), W = long(x.width());
    double total = 0.0;
    for (const auto& l : p.lobes) total += l.weight;
    std::vector<double> out(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) out[i] = (1.0 - p.fraction) * double(x[i]);
    for (const auto& l : p.lobes) {
        const double w = p.fraction * l.weight / total, s = l.sigma;
        const long r = long(std::ceil(3.0 * s));
        for (long i = 0; i < H; ++i)
            for (long j = 0; j < W; ++j) {
                double z = 0.0;
                for (long di = -r; di <= r; ++di)
                    for (long dj = -r; dj <= r; ++dj)
                        if (i + di >= 0 && i + di < H && j + dj >= 0 && j + dj < W) z += std::exp(-(di * di + dj * dj) / (2 * s * s));
                for (long di = -r; di <= r; ++di)
                    for (long dj = -r; dj <= r; ++dj)
                        if (i + di >= 0 && i + di < H && j + dj >= 0 && j + dj < W)
                            out[std::size_t((i + di) * W + j + dj)] += w * double(x(std::size_t(i), std::size_t(j))) *
                                                                        std::exp(-(di * di + dj * dj) / (2 * s * s)) / z;
            }
    }
    return out;
}

// A stage that counts how often it runs (to see the scene skip it).
struct CountingStage {
    static constexpr std::string_view name = "counting";
    static constexpr StageOrder order = StageOrder::attenuation;
    static constexpr bool linear = true;
    static constexpr bool observation_only = false;
    static constexpr bool training_only = false;
    bool identity = true;
    mutable int runs = 0;
    bool is_identity() const { return identity; }
    std::optional<Extent> extent() const { return std::nullopt; }
    void apply(const Image& in, Image& out) const {
        ++runs;
        Image r(in.extent());
        for (std::size_t i = 0; i < in.size(); ++i) r[i] = 2.0f * in[i];
        out = std::move(r);
    }
    void adjoint(const Image& in, Image& out) const { apply(in, out); }
};

struct ThreadCount {
    explicit ThreadCount(std::size_t n) : saved(num_threads()) { set_num_threads(n); }
    ~ThreadCount() { set_num_threads(saved); }
    std::size_t saved;
};

}  // namespace

static_assert(SceneStage<Defocus> && SceneStage<FastDefocus> && SceneStage<Subsurface> && SceneStage<Attenuation> && SceneStage<Noise> &&
              SceneStage<Misregistration> && SceneStage<CountingStage>);
static_assert(Scene<Defocus, Attenuation>::has<Defocus> && !Scene<Defocus, Attenuation>::has<Noise>);
static_assert(Scene<Attenuation>::stage_count == 1);
// Order and training-only rules (the static_asserts of BasicScene use exactly these checks).
static_assert(detail::stages_in_order<Defocus, Subsurface, Attenuation, Misregistration, Noise>());
static_assert(!detail::stages_in_order<Attenuation, Defocus>() && !detail::stages_in_order<Noise, Noise>());
static_assert(Misregistration::training_only && !Defocus::training_only && !Noise::training_only);

TEST_CASE("scene stages: Defocus matches the scatter loop of docs/design.md §3 and SpatialBlur") {
    const Image depth = test_depth(23, 31), x = random_image(23, 31, 5);
    Defocus d;
    CHECK(d.is_identity());
    d.set_from_depth(depth, 90.0, SceneParams{});
    CHECK_FALSE(d.is_identity());
    CHECK(d.extent() == Extent{23, 31});
    const Image sigma = sigma_map_from_depth(depth, 90.0);
    CHECK(identical(d.sigma(), sigma));
    Image out;
    d.apply(x, out);
    CHECK(max_abs_diff(out, reference_blur(sigma, x)) < 2e-5);
    CHECK(identical(out, SpatialBlur(sigma).apply(x)));
}

TEST_CASE("scene stages: Subsurface matches its definition, conserves energy and has heavy tails") {
    SubsurfaceParams p;
    p.fraction = 0.4;
    p.lobes = {{0.6, 1.0}, {0.3, 2.0}, {0.1, 4.5}};
    const Subsurface s(p);
    const Image x = random_image(26, 33, 9);
    const Image y = s.apply(x);
    CHECK(max_abs_diff(y, reference_subsurface(p, x)) < 1e-5);
    // Kᵀ1 = 1: every source keeps its energy (in-image normalisation), so sums are preserved.
    const Image ones(26, 33, 1.0f);
    CHECK(max_abs_diff(s.adjoint(ones), ones) < 2e-6);
    double sx = 0.0, sy = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) { sx += x[i]; sy += y[i]; }
    CHECK(rel_err(sx, sy) < 1e-6);
    // Out of place and in place agree.
    Image z = x;
    s.apply(z, z);
    CHECK(identical(z, y));

    // The point-spread function's marginal has kurtosis > 3 (a Gaussian's): heavier tails.
    SubsurfaceParams all = SubsurfaceParams{};
    all.fraction = 1.0;
    const std::size_t n = 81;
    Image delta(n, n, 0.0f);
    delta(n / 2, n / 2) = 1.0f;
    const Image psf = Subsurface(all).apply(delta);
    double m0 = 0.0, m2 = 0.0, m4 = 0.0;
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) {
            const double d = double(j) - double(n / 2), v = psf(i, j);
            m0 += v;
            m2 += v * d * d;
            m4 += v * d * d * d * d;
        }
    CHECK(m0 == doctest::Approx(1.0).epsilon(1e-5));
    const double kurtosis = (m4 / m0) / ((m2 / m0) * (m2 / m0));
    MESSAGE("default subsurface profile: marginal kurtosis " << kurtosis << " (Gaussian: 3)");
    CHECK(kurtosis > 4.0);

    CHECK_THROWS_AS(Subsurface(SubsurfaceParams{1.5, {}}), std::invalid_argument);
    CHECK_THROWS_AS(Subsurface(SubsurfaceParams{0.5, {{-1.0, 2.0}}}), std::invalid_argument);
    CHECK_THROWS_AS(Subsurface(SubsurfaceParams{0.5, {{1.0, std::nan("")}}}), std::invalid_argument);
    CHECK_THROWS_AS(Subsurface(SubsurfaceParams{0.5, {}}), std::invalid_argument);
}

TEST_CASE("scene stages: Attenuation is the pixelwise product") {
    const Image depth = test_depth(17, 45), x = random_image(17, 45, 3);
    Attenuation a;
    CHECK(a.is_identity());
    a.set_from_depth(depth, 0.0, SceneParams{});
    const Image amap = attenuation_from_depth(depth);
    const Image y = a.apply(x);
    bool exact = true;
    for (std::size_t i = 0; i < x.size(); ++i) exact = exact && y[i] == x[i] * amap[i];
    CHECK(exact);
    CHECK_THROWS_AS(a.set(Image(4, 4, 0.0f)), std::domain_error);
    CHECK_THROWS_AS(a.set(Image(4, 4, -1.0f)), std::domain_error);
    CHECK_THROWS_AS(a.apply(Image(4, 4)), std::invalid_argument);
}

TEST_CASE("scene stages: Misregistration is a bilinear shift with zero outside") {
    const Image x = random_image(19, 24, 11);
    // Reference: sample x (zero outside) bilinearly at (i − dy, j − dx).
    auto at = [&](long i, long j) { return i < 0 || j < 0 || i >= 19 || j >= 24 ? 0.0 : double(x(std::size_t(i), std::size_t(j))); };
    for (const std::pair<double, double>& shift : std::vector<std::pair<double, double>>{{0.3, -0.7}, {-1.25, 2.5}, {2.0, -3.0}, {0.0, 0.5}, {-0.999, 0.001}, {30.0, 0.0}}) {
        const double dy = shift.first, dx = shift.second;
        const Misregistration m(dy, dx);
        const Image y = m.apply(x);
        double err = 0.0;
        for (long i = 0; i < 19; ++i)
            for (long j = 0; j < 24; ++j) {
                const double py = double(i) - dy, px = double(j) - dx;
                const long y0 = long(std::floor(py)), x0 = long(std::floor(px));
                const double ty = py - double(y0), tx = px - double(x0);
                const double ref = (1 - ty) * ((1 - tx) * at(y0, x0) + tx * at(y0, x0 + 1)) + ty * ((1 - tx) * at(y0 + 1, x0) + tx * at(y0 + 1, x0 + 1));
                err = std::max(err, std::fabs(ref - double(y(std::size_t(i), std::size_t(j)))));
            }
        CHECK_MESSAGE(err < 1e-6, "shift " << dy << ", " << dx);
    }
    // An integer shift moves pixels exactly.
    const Image y = Misregistration(2.0, -3.0).apply(x);
    CHECK(y(5, 7) == x(3, 10));
    CHECK(y(0, 7) == 0.0f);
    CHECK(Misregistration().is_identity());
    CHECK_THROWS_AS(Misregistration(std::nan(""), 0.0), std::invalid_argument);
}

TEST_CASE("scene stages: Noise is reproducible from its seed and has the requested std") {
    const Image zero(256, 256, 0.0f);
    const Noise n1(0.05, 7);
    const Image a = n1.apply(zero), b = Noise(0.05, 7).apply(zero), c = Noise(0.05, 8).apply(zero);
    CHECK(identical(a, b));
    CHECK_FALSE(identical(a, c));
    double s = 0.0, s2 = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) { s += a[i]; s2 += double(a[i]) * a[i]; }
    const double mean = s / double(a.size()), sd = std::sqrt(s2 / double(a.size()) - mean * mean);
    CHECK(std::fabs(mean) < 0.05 * 4.0 / 256.0);  // 4 standard errors
    CHECK(sd == doctest::Approx(0.05).epsilon(0.02));
    // Thread-count independent.
    {
        ThreadCount one(1);
        CHECK(identical(Noise(0.05, 7).apply(zero), a));
    }

    // Per pixel: σn 0 on the left third, 0.02 in the middle, 0.08 on the right.
    Image map(256, 255, 0.0f);
    for (std::size_t i = 0; i < 256; ++i)
        for (std::size_t j = 0; j < 255; ++j) map(i, j) = j < 85 ? 0.0f : j < 170 ? 0.02f : 0.08f;
    const Image base = random_image(256, 255, 4);
    const Noise pn(map, 3);
    CHECK(pn.per_pixel());
    const Image r = pn.apply(base);
    CHECK(identical(r, Noise(map, 3).apply(base)));
    double sq[3] = {0, 0, 0};
    for (std::size_t i = 0; i < 256; ++i)
        for (std::size_t j = 0; j < 255; ++j) {
            const double d = double(r(i, j)) - double(base(i, j));
            sq[j / 85] += d * d;
        }
    CHECK(sq[0] == 0.0);  // σn = 0 leaves pixels untouched
    CHECK(std::sqrt(sq[1] / (256.0 * 85)) == doctest::Approx(0.02).epsilon(0.03));
    CHECK(std::sqrt(sq[2] / (256.0 * 85)) == doctest::Approx(0.08).epsilon(0.03));
    CHECK_THROWS_AS(Noise(-0.1, 0), std::invalid_argument);
    CHECK_THROWS_AS(Noise(Image(4, 4, -0.1f), 0), std::domain_error);
}

TEST_CASE("scene stages: adjoint dot-product tests of every linear stage") {
    const Extent e{29, 37};
    const Image depth = test_depth(e.h, e.w);
    Defocus d;
    d.set_from_depth(depth, 60.0, SceneParams{});
    FastDefocus fd(FastDefocus::Options{6});
    fd.set_from_depth(depth, 60.0, SceneParams{});
    CHECK(fd.blur()->levels().size() == 6);
    Attenuation a;
    a.set_from_depth(depth, 60.0, SceneParams{});
    SubsurfaceParams sp;
    sp.fraction = 0.5;
    const Subsurface s(sp);
    const Misregistration m(0.37, -1.62);
    auto check = [&](const auto& st, const char* what) {
        const double err = adjoint_error(
            e, [&](const Image& x) { Image o; st.apply(x, o); return o; }, [&](const Image& u) { Image o; st.adjoint(u, o); return o; }, 17);
        CHECK_MESSAGE(err < 1e-5, what << ": relative error " << err);
    };
    check(d, "Defocus");
    check(fd, "FastDefocus");
    check(a, "Attenuation");
    check(s, "Subsurface");
    check(m, "Misregistration");
}

TEST_CASE("scene: composed linear part and F have exact adjoints; apply runs the stages in order") {
    const Extent e{32, 41};
    const Image depth = test_depth(e.h, e.w), x = random_image(e.h, e.w, 21);
    TrainingScene<Defocus, Subsurface, Attenuation, Misregistration, Noise> t;
    t.set_from_depth(depth, 150.0);
    t.stage<Subsurface>().set_fraction(0.3);
    t.stage<Misregistration>().set(-0.4, 0.8);
    t.stage<Noise>().set(0.01, 5);
    CHECK(t.active_stages() == std::vector<std::string_view>{"defocus", "subsurface", "attenuation", "misregistration", "noise"});

    const double e_lin = adjoint_error(e, [&](const Image& v) { return t.apply_linear(v); }, [&](const Image& u) { return t.adjoint(u); }, 31);
    const double e_mod = adjoint_error(e, [&](const Image& v) { return t.apply_model(v); }, [&](const Image& u) { return t.adjoint_model(u); }, 33);
    CHECK(e_lin < 1e-5);
    CHECK(e_mod < 1e-5);

    // Order: defocus, subsurface, attenuation, misregistration, noise — stage by stage.
    const auto& st = t;
    Image ref;
    st.stage<Defocus>().apply(x, ref);
    st.stage<Subsurface>().apply(ref, ref);
    const Image model_ref = st.stage<Attenuation>().apply(ref);
    const Image lin_ref = st.stage<Misregistration>().apply(model_ref);
    const Image all_ref = st.stage<Noise>().apply(lin_ref);
    CHECK(identical(t.apply_model(x), model_ref));
    CHECK(identical(t.apply_linear(x), lin_ref));
    CHECK(identical(t.apply(x), all_ref));
    // In place equals out of place.
    Image y = x;
    t.apply(y, y);
    CHECK(identical(y, all_ref));
    // The adjoint in reverse order.
    const Image u = random_image(e.h, e.w, 40, -1.0f, 1.0f);
    Image adj;
    st.stage<Misregistration>().adjoint(u, adj);
    st.stage<Attenuation>().adjoint(adj, adj);
    st.stage<Subsurface>().adjoint(adj, adj);
    st.stage<Defocus>().adjoint(adj, adj);
    CHECK(max_abs_diff(t.adjoint(u), adj) < 1e-6);

    // Same results whatever the thread count.
    Image one, two;
    {
        ThreadCount c(1);
        one = t.apply(x);
    }
    {
        ThreadCount c(2);
        two = t.apply(x);
    }
    CHECK(identical(one, two));
}

TEST_CASE("scene: Scene<Defocus, Attenuation> equals ForwardModel on the same maps") {
    const Image depth = test_depth(40, 52), x = random_image(40, 52, 8), u = random_image(40, 52, 9, -1.0f, 1.0f);
    for (double h : {0.0, 100.0, 255.0}) {
        const ForwardModel F = forward_model_from_depth(depth, h);
        Scene<Defocus, Attenuation> s;
        s.set_from_depth(depth, h);
        CHECK(identical(s.apply(x), F.apply(x)));
        CHECK(identical(s.apply_linear(x), F.apply(x)));
        CHECK(identical(s.adjoint(u), F.adjoint(u)));
        CHECK(identical(s.adjoint_model(u), F.adjoint(u)));
        // The fast blur: Scene<FastDefocus, Attenuation> equals FastForwardModel.
        Scene<FastDefocus, Attenuation> fs(FastDefocus(FastDefocus::Options{5}), Attenuation());
        fs.set_from_depth(depth, h);
        const FastForwardModel FF(F.sigma(), F.attenuation(), 5);
        CHECK(identical(fs.apply(x), FF.apply(x)));
        CHECK(identical(fs.adjoint(u), FF.adjoint(u)));
        // With the maps set explicitly, too.
        Scene<Defocus, Attenuation> m(Defocus(F.sigma()), Attenuation(F.attenuation()));
        CHECK(identical(m.apply(x), F.apply(x)));
    }
}

TEST_CASE("scene: stages whose parameters are the identity are skipped") {
    const Image x = random_image(21, 18, 2);
    // Default stages are the identity: nothing runs and the output is the input.
    Scene<Defocus, Subsurface, Attenuation, Noise> s;
    CHECK(s.is_identity());
    CHECK(s.active_stages().empty());
    CHECK(identical(s.apply(x), x));
    CHECK(identical(s.adjoint(x), x));
    // Explicit identity parameters: σ = 0, a = 1, f = 0, σn = 0.
    s.stage<Defocus>().set_sigma(Image(21, 18, 0.0f));
    s.stage<Attenuation>().set(Image(21, 18, 1.0f));
    s.stage<Subsurface>().set_fraction(0.0);
    s.stage<Noise>().set(0.0, 1);
    CHECK(s.stage<Defocus>().is_identity());
    CHECK(s.stage<Attenuation>().is_identity());
    CHECK(s.active_stages().empty());
    CHECK(identical(s.apply(x), x));
    // A stage that counts its runs: skipped while it reports the identity.
    Scene<Defocus, CountingStage> c;
    CHECK(identical(c.apply(x), x));
    CHECK(c.stage<CountingStage>().runs == 0);
    c.stage<CountingStage>().identity = false;
    CHECK(c.active_stages() == std::vector<std::string_view>{"counting"});
    const Image y = c.apply(x);
    CHECK(c.stage<CountingStage>().runs == 1);
    CHECK(y(3, 4) == 2.0f * x(3, 4));
    // Only the attenuation active: out = a ⊙ x, no blur.
    Scene<Defocus, Attenuation> da;
    Image amap(21, 18, 0.5f);
    da.stage<Attenuation>().set(amap);
    CHECK(da.active_stages() == std::vector<std::string_view>{"attenuation"});
    const Image z = da.apply(x);
    CHECK(z(5, 5) == 0.5f * x(5, 5));
}

TEST_CASE("scene: size mismatches and bad inputs are errors") {
    Scene<Defocus, Attenuation> s;
    s.set_from_depth(test_depth(10, 12), 50.0);
    CHECK_THROWS_AS(s.apply(Image(10, 13)), std::invalid_argument);
    CHECK_THROWS_AS(s.adjoint(Image(11, 12)), std::invalid_argument);
    Image nan(10, 12, 0.5f);
    nan(3, 3) = std::nanf("");
    CHECK_THROWS_AS(s.apply(nan), std::domain_error);
    Scene<Attenuation> a;
    CHECK_THROWS_AS(a.apply(Image()), std::invalid_argument);
    CHECK_THROWS_AS(s.set_from_depth(test_depth(10, 12), 300.0), std::invalid_argument);
}

// ---- the CLI helper tools/scene_args.hpp -------------------------------------------------------

namespace {
prodeb_cli::Args scene_args(const std::vector<std::string>& argv) { return prodeb_cli::Args(argv, prodeb_cli::with_scene_options({"image"}), {}); }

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
    std::string file(const std::string& name) const { return (path / name).string(); }
};
}  // namespace

TEST_CASE("scene_args: usage errors are found before any file is read") {
    using prodeb_cli::UsageError;
    using prodeb_cli::parse_scene_options;
    // None of these files exist: every error below must be a usage error.
    CHECK_THROWS_AS(parse_scene_options(scene_args({})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--depth", "d.png", "--sigma-map", "s.pfm", "--atten-map", "a.pfm"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--sigma-map", "s.pfm"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--atten-map", "a.pfm"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--sigma-map", "s.pfm", "--atten-map", "a.pfm", "--focus", "3"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--sigma-map", "s.pfm", "--atten-map", "a.pfm", "--blur-gain", "3"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--depth", "d.png", "--focus", "256"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--depth", "d.png", "--focus", "-1"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--depth", "d.png", "--focus", "1x"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--depth", "d.png", "--blur-gain", "-0.5"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--depth", "d.png", "--atten-gain", "-1"})), UsageError);
    CHECK_THROWS_AS(parse_scene_options(scene_args({"--depth", "d.png", "--atten-gain", "nan"})), UsageError);
    CHECK_THROWS_AS(scene_args({"--depth", "d.png", "--target-scale", "1"}), UsageError);  // not declared here
    const prodeb_cli::SceneOptions o = parse_scene_options(scene_args({"--depth", "d.png", "--focus", "12.5", "--blur-gain", "5", "--atten-gain", "0.3"}));
    CHECK(o.source == prodeb_cli::SceneOptions::Source::depth);
    CHECK(*o.focus == 12.5);
    CHECK(o.params.blur_gain == 5.0);
    CHECK(o.params.atten_gain == 0.3);
    const prodeb_cli::Args ts(std::vector<std::string>{"--target-scale", "0.5"}, prodeb_cli::with_target_scale_option({}), {});
    CHECK(prodeb_cli::parse_target_scale(ts) == 0.5);
    const prodeb_cli::Args ts0(std::vector<std::string>{"--target-scale", "0"}, prodeb_cli::with_target_scale_option({}), {});
    CHECK_THROWS_AS(prodeb_cli::parse_target_scale(ts0), UsageError);
}

TEST_CASE("scene_args: maps from a depth file or from map files; runtime errors name the file") {
    const TempDir dir("scene_args");
    const Image depth = test_depth(12, 16);
    Image depth8(12, 16);
    for (std::size_t i = 0; i < depth.size(); ++i) depth8[i] = std::round(depth[i]) / 255.0f;
    write_image(dir.file("d.png"), depth8);
    const Image d = load_depth_map(dir.file("d.png"));
    const ForwardModel ref = forward_model_from_depth(d, median(d), SceneParams{});

    const auto maps = prodeb_cli::load_scene_maps(prodeb_cli::parse_scene_options(scene_args({"--depth", dir.file("d.png")})), {12, 16}, "image");
    CHECK(*maps.focus == median(d));
    CHECK(identical(maps.sigma, ref.sigma()));
    CHECK(identical(maps.attenuation, ref.attenuation()));
    const Image x = random_image(12, 16, 3);
    CHECK(identical(maps.forward_model().apply(x), ref.apply(x)));

    write_image(dir.file("s.pfm"), ref.sigma());
    write_image(dir.file("a.pfm"), ref.attenuation());
    const ForwardModel from_maps =
        prodeb_cli::forward_model_from_args(scene_args({"--sigma-map", dir.file("s.pfm"), "--atten-map", dir.file("a.pfm")}), {12, 16}, "image");
    CHECK(identical(from_maps.apply(x), ref.apply(x)));

    // Size mismatch and unreadable files: runtime errors (not usage errors) naming the file.
    auto message = [](auto&& f) {
        try {
            f();
        } catch (const prodeb_cli::UsageError&) {
            return std::string("usage error");
        } catch (const std::exception& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string m1 = message([&] { (void)prodeb_cli::forward_model_from_args(scene_args({"--depth", dir.file("d.png")}), {12, 17}, "image 'x.png'"); });
    CHECK(m1.find("d.png") != std::string::npos);
    CHECK(m1.find("x.png") != std::string::npos);
    const std::string m2 = message([&] { (void)prodeb_cli::forward_model_from_args(scene_args({"--depth", dir.file("none.png")}), {12, 16}, "image"); });
    CHECK(m2.find("none.png") != std::string::npos);
    Image bad_a = ref.attenuation();
    bad_a(2, 2) = 0.0f;
    write_image(dir.file("bad_a.pfm"), bad_a);
    CHECK_THROWS_AS(prodeb_cli::forward_model_from_args(scene_args({"--sigma-map", dir.file("s.pfm"), "--atten-map", dir.file("bad_a.pfm")}), {12, 16}, "image"),
                    std::domain_error);
}
}  // namespace test_scene
