// SPDX-License-Identifier: MIT
// Wiener pre-conditioning (docs/design.md §4): against a plain reference built from naive DFTs, the
// σ = 0 identity, clipping, the partition of unity, improvement over the unprocessed target,
// K behaviour, thread independence and argument checks.
#include <doctest/doctest.h>

#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace test_wiener {  // one namespace per file: the suite is built as a unity build

using test_helpers::max_abs_diff;

namespace {

using cd = std::complex<double>;
constexpr double pi = 3.14159265358979323846;

struct Rng {
    std::uint64_t s;
    double next() {  // uniform in [0, 1)
        s += 0x9E3779B97F4A7C15ull;
        std::uint64_t z = s;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        return static_cast<double>(z >> 11) / 9007199254740992.0;
    }
};

prodeb::Image uniform(std::size_t h, std::size_t w, double lo, double hi, std::uint64_t seed) {
    Rng r{seed};
    prodeb::Image img(h, w);
    for (std::size_t i = 0; i < img.size(); ++i) img[i] = static_cast<float>(lo + (hi - lo) * r.next());
    return img;
}

// A target with structure at all scales: sinusoids plus pixel noise, in [0.1, 0.9].
prodeb::Image texture(std::size_t h, std::size_t w, std::uint64_t seed) {
    Rng r{seed};
    prodeb::Image img(h, w);
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x) {
            const double v = 0.5 + 0.15 * std::sin(0.45 * double(x) + 0.3 * double(y)) + 0.1 * std::sin(1.3 * double(x) - 0.9 * double(y)) +
                             0.15 * (r.next() - 0.5);
            img(y, x) = static_cast<float>(v);
        }
    return img;
}

prodeb::Image constant(std::size_t h, std::size_t w, float v) { return prodeb::Image(h, w, v); }

// Mean squared error over the interior (a border of `crop` pixels left out).
double mse_interior(const prodeb::Image& a, const prodeb::Image& b, std::size_t crop) {
    double s = 0;
    std::size_t n = 0;
    for (std::size_t y = crop; y + crop < a.height(); ++y)
        for (std::size_t x = crop; x + crop < a.width(); ++x) {
            const double d = double(a(y, x)) - double(b(y, x));
            s += d * d;
            ++n;
        }
    return s / double(n);
}

double gradient_energy(const prodeb::Image& p) {
    double s = 0;
    for (std::size_t y = 0; y + 1 < p.height(); ++y)
        for (std::size_t x = 0; x + 1 < p.width(); ++x) {
            const double dx = double(p(y, x + 1)) - double(p(y, x)), dy = double(p(y + 1, x)) - double(p(y, x));
            s += dx * dx + dy * dy;
        }
    return s;
}

bool all_in_unit_range(const prodeb::Image& p) {
    for (std::size_t i = 0; i < p.size(); ++i)
        if (!std::isfinite(p[i]) || p[i] < 0.0f || p[i] > 1.0f) return false;
    return true;
}

prodeb::Image quotient(const prodeb::Image& t, const prodeb::Image& a) {
    prodeb::Image q(t.extent());
    for (std::size_t i = 0; i < q.size(); ++i) q[i] = t[i] / a[i];
    return q;
}

// ---- a plain reference of the method, written from the spec with naive DFTs --------------------

std::vector<cd> naive_dft2(const std::vector<cd>& x, std::size_t n, int sign) {
    std::vector<cd> X(n * n);
    for (std::size_t u = 0; u < n; ++u)
        for (std::size_t v = 0; v < n; ++v) {
            cd s = 0;
            for (std::size_t r = 0; r < n; ++r)
                for (std::size_t c = 0; c < n; ++c) s += x[r * n + c] * std::polar(1.0, sign * 2.0 * pi * double((r * u + c * v) % n) / double(n));
            X[u * n + v] = sign > 0 ? s / double(n * n) : s;
        }
    return X;
}

// Mirror index into [0, n): …c b a | a b c … c b a | a b c…
long mirror(long i, long n) {
    while (i < 0 || i >= n) i = i < 0 ? -1 - i : 2 * n - 1 - i;
    return i;
}

prodeb::Image reference_wiener(const prodeb::Image& t, const prodeb::Image& sig, const prodeb::Image& a, std::size_t T, double K, bool unit_dc) {
    const long H = long(t.height()), W = long(t.width()), half = long(T / 2);
    std::vector<double> acc(t.size(), 0.0), wsum(t.size(), 0.0);
    for (long ys = -half; ys <= H - 1; ys += half)
        for (long xs = -half; xs <= W - 1; xs += half) {
            // OTF of the centre σ: the normalised 2-D kernel placed circularly, then a 2-D DFT.
            const double s = sig(std::size_t(mirror(ys + half, H)), std::size_t(mirror(xs + half, W)));
            std::vector<cd> k(T * T, 0.0);
            if (s == 0) {
                k[0] = 1;
            } else {
                const long r = long(std::ceil(3.0 * s));
                double z = 0;
                for (long di = -r; di <= r; ++di)
                    for (long dj = -r; dj <= r; ++dj) z += std::exp(-double(di * di + dj * dj) / (2 * s * s));
                for (long di = -r; di <= r; ++di)
                    for (long dj = -r; dj <= r; ++dj)
                        k[std::size_t(((di % long(T)) + long(T)) % long(T)) * T + std::size_t(((dj % long(T)) + long(T)) % long(T))] +=
                            std::exp(-double(di * di + dj * dj) / (2 * s * s)) / z;
            }
            const std::vector<cd> Hf = naive_dft2(k, T, -1);
            std::vector<cd> q(T * T);
            for (long i = 0; i < long(T); ++i)
                for (long j = 0; j < long(T); ++j) {
                    const std::size_t yy = std::size_t(mirror(ys + i, H)), xx = std::size_t(mirror(xs + j, W));
                    q[std::size_t(i) * T + std::size_t(j)] = double(t(yy, xx)) / double(a(yy, xx));
                }
            std::vector<cd> Q = naive_dft2(q, T, -1);
            const double c = unit_dc ? (std::norm(Hf[0]) + K) / Hf[0].real() : 1.0;
            for (std::size_t f = 0; f < T * T; ++f) Q[f] = c * std::conj(Hf[f]) * Q[f] / (std::norm(Hf[f]) + K);
            const std::vector<cd> p = naive_dft2(Q, T, +1);
            for (long i = 0; i < long(T); ++i)
                for (long j = 0; j < long(T); ++j) {
                    const long y = ys + i, x = xs + j;
                    if (y < 0 || y >= H || x < 0 || x >= W) continue;
                    const double wy = std::pow(std::sin(pi * (double(i) + 0.5) / double(T)), 2);
                    const double wx = std::pow(std::sin(pi * (double(j) + 0.5) / double(T)), 2);
                    const double v = std::clamp(p[std::size_t(i) * T + std::size_t(j)].real(), 0.0, 1.0);
                    acc[std::size_t(y * W + x)] += wy * wx * v;
                    wsum[std::size_t(y * W + x)] += wy * wx;
                }
        }
    prodeb::Image out(t.extent());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = float(acc[i] / wsum[i]);
    return out;
}

}  // namespace

TEST_CASE("wiener: matches a plain reference built from naive DFTs") {
    struct Case {
        std::size_t h, w, tile;
        double K;
        bool unit_dc;
    };
    for (const Case& c : {Case{21, 26, 8, 0.01, true}, Case{13, 9, 8, 0.001, false}, Case{3, 5, 4, 0.05, true}, Case{10, 17, 6, 0.0, true}}) {
        CAPTURE(c.h);
        CAPTURE(c.w);
        CAPTURE(c.tile);
        const prodeb::Image t = uniform(c.h, c.w, 0.0, 0.75, c.h * 31 + c.w);
        prodeb::Image sig = uniform(c.h, c.w, 0.0, 2.5, c.h + 7);
        for (std::size_t x = 0; x < c.w; x += 3) sig(0, x) = 0.0f;  // some σ = 0 centres
        const prodeb::Image a = uniform(c.h, c.w, 0.75, 1.0, c.w + 9);
        prodeb::WienerOptions o;
        o.tile = c.tile;
        o.K = c.K;
        o.unit_dc_gain = c.unit_dc;
        const prodeb::Image got = prodeb::wiener_precondition(t, sig, a, o);
        const prodeb::Image ref = reference_wiener(t, sig, a, c.tile, c.K, c.unit_dc);
        CHECK(max_abs_diff(got, ref) < 1e-6);  // measured <= 1.5e-7 (float output rounding)
    }
}

TEST_CASE("wiener: sigma = 0 everywhere returns T'/a (unit DC gain) or T'/(a(1+K)) (literal filter)") {
    const std::size_t sizes[][2] = {{1, 1}, {5, 7}, {37, 53}, {64, 64}, {30, 100}};
    for (const auto& s : sizes)
        for (std::size_t tile : {4u, 16u, 64u}) {
            CAPTURE(s[0]);
            CAPTURE(s[1]);
            CAPTURE(tile);
            const prodeb::Image t = uniform(s[0], s[1], 0.0, 0.8, s[0] * 100 + s[1]);
            const prodeb::Image a = uniform(s[0], s[1], 0.8, 1.0, s[1] + 3);
            const prodeb::Image q = quotient(t, a);
            prodeb::WienerOptions o;
            o.tile = tile;
            // The default, literal filter conj(H)/(|H|²+K) is 1/(1+K) at σ = 0.
            prodeb::Image q_lit = q;
            for (std::size_t i = 0; i < q_lit.size(); ++i) q_lit[i] = float(double(q[i]) / (1.0 + o.K));
            CHECK(max_abs_diff(prodeb::wiener_precondition(t, constant(s[0], s[1], 0.0f), a, o), q_lit) < 1e-6);
            o.unit_dc_gain = true;
            CHECK(max_abs_diff(prodeb::wiener_precondition(t, constant(s[0], s[1], 0.0f), a, o), q) < 1e-6);
        }
}

TEST_CASE("wiener: the output is always finite and clipped to [0, 1]") {
    const prodeb::Image t = uniform(40, 50, -0.5, 1.5, 11);
    const prodeb::Image sig = uniform(40, 50, 0.0, 4.0, 12);
    const prodeb::Image a = uniform(40, 50, 0.5, 1.0, 13);
    for (double K : {0.0, 1e-3, 0.01, 1.0}) {
        CAPTURE(K);
        prodeb::WienerOptions o;
        o.tile = 16;
        o.K = K;
        const prodeb::Image p = prodeb::wiener_precondition(t, sig, a, o);
        CHECK(all_in_unit_range(p));
        if (K <= 0.01) {  // clipping is active at both ends (a large K smooths the extremes away)
            CHECK(*std::max_element(p.data(), p.data() + p.size()) == 1.0f);
            CHECK(*std::min_element(p.data(), p.data() + p.size()) == 0.0f);
        }
    }
    // q = 1.8 everywhere clips to 1 (the blend of all-1 tiles; float accumulation rounding only).
    const prodeb::Image p = prodeb::wiener_precondition(constant(9, 9, 0.9f), constant(9, 9, 0.0f), constant(9, 9, 0.5f));
    CHECK(max_abs_diff(p, constant(9, 9, 1.0f)) < 1e-6);
    const prodeb::Image p2 = prodeb::wiener_precondition(constant(9, 9, 0.9f), constant(9, 9, 2.0f), constant(9, 9, 0.5f));
    CHECK(max_abs_diff(p2, constant(9, 9, 1.0f)) < 1e-6);
}

TEST_CASE("wiener: the sin^2 windows are a partition of unity, borders included") {
    for (std::size_t tile : {4u, 6u, 16u, 64u, 128u}) {
        const std::vector<double> w = prodeb::wiener_window(tile);
        for (std::size_t t = 0; t < tile / 2; ++t) CHECK(std::abs(w[t] + w[t + tile / 2] - 1.0) < 1e-15);
        for (std::size_t n : {1u, 2u, 5u, 7u, 37u, 53u, 64u, 65u, 200u}) {
            CAPTURE(tile);
            CAPTURE(n);
            // The library's own normaliser factor.
            for (double c : prodeb::wiener_window_coverage(n, tile)) CHECK(std::abs(c - 1.0) < 1e-12);
            // Independently: accumulate the 2-D windows of every tile of an n×(n+3) image.
            const std::size_t h = n, wd = n + 3;
            std::vector<double> sum(h * wd, 0.0);
            for (std::size_t iy = 0; iy < prodeb::wiener_tile_count(h, tile); ++iy)
                for (std::size_t ix = 0; ix < prodeb::wiener_tile_count(wd, tile); ++ix)
                    for (std::size_t i = 0; i < tile; ++i)
                        for (std::size_t j = 0; j < tile; ++j) {
                            const std::ptrdiff_t y = prodeb::wiener_tile_start(iy, tile) + std::ptrdiff_t(i);
                            const std::ptrdiff_t x = prodeb::wiener_tile_start(ix, tile) + std::ptrdiff_t(j);
                            if (y >= 0 && y < std::ptrdiff_t(h) && x >= 0 && x < std::ptrdiff_t(wd)) sum[std::size_t(y) * wd + std::size_t(x)] += w[i] * w[j];
                        }
            double worst = 0;
            for (double s : sum) worst = std::max(worst, std::abs(s - 1.0));
            CHECK(worst < 1e-12);
        }
    }
}

TEST_CASE("wiener: the OTF is the DFT of the circularly placed normalised Gaussian") {
    for (double s : {0.0, 0.4, 1.5, 3.0, 20.0})
        for (std::size_t tile : {4u, 16u, 64u}) {
            CAPTURE(s);
            CAPTURE(tile);
            const std::vector<double> h = prodeb::wiener_otf(s, tile);
            std::vector<double> k(tile, 0.0);
            const long r = s > 0 ? long(std::ceil(3 * s)) : 0;
            double z = 0;
            for (long d = -r; d <= r; ++d) z += s > 0 ? std::exp(-double(d * d) / (2 * s * s)) : 1.0;
            for (long d = -r; d <= r; ++d) k[std::size_t(((d % long(tile)) + long(tile)) % long(tile))] += (s > 0 ? std::exp(-double(d * d) / (2 * s * s)) : 1.0) / z;
            for (std::size_t u = 0; u < tile; ++u) {
                cd ref = 0;
                for (std::size_t t = 0; t < tile; ++t) ref += k[t] * std::polar(1.0, -2 * pi * double((u * t) % tile) / double(tile));
                CHECK(std::abs(h[u] - ref.real()) < 1e-13);
                CHECK(std::abs(ref.imag()) < 1e-13);  // the kernel is even: H is real
                CHECK(h[u] == doctest::Approx(h[(tile - u) % tile]).epsilon(1e-12));
            }
            CHECK(std::abs(h[0] - 1.0) < 1e-14);
        }
}

TEST_CASE("wiener: constant sigma, F(P) is closer to T' than F(T') and F(T'/a), for tiles 16..128") {
    const std::size_t n = 96;
    const prodeb::Image ts = [&] {
        prodeb::Image t = texture(n, n, 5);
        for (std::size_t i = 0; i < t.size(); ++i) t[i] *= float(1.0 / (1.15 * 1.15));
        return t;
    }();
    const prodeb::Image sig = constant(n, n, 1.5f);
    const prodeb::Image a = constant(n, n, float(1.0 / (1.1 * 1.1)));
    const prodeb::ForwardModel F(sig, a);
    const std::size_t crop = 8;
    const double e_t = mse_interior(F.apply(ts), ts, crop);
    const double e_q = mse_interior(F.apply(quotient(ts, a)), ts, crop);
    for (std::size_t tile : {16u, 32u, 64u, 128u}) {
        CAPTURE(tile);
        prodeb::WienerOptions o;
        o.tile = tile;
        const prodeb::Image p = prodeb::wiener_precondition(ts, sig, a, o);
        REQUIRE(all_in_unit_range(p));
        const double e_p = mse_interior(F.apply(p), ts, crop);
        CAPTURE(e_t);
        CAPTURE(e_q);
        CAPTURE(e_p);
        CHECK(e_p < e_t);
        CHECK(e_p < 0.75 * e_q);  // measured ≈ 0.65 (white-noise detail above the cut-off stays lost)
    }
}

// Every |W| decreases with K (unit DC gain: dW/dK = H(H²−1)/(H²+K)² ≤ 0), so P gets smoother. The
// distance to q shrinks while the amplification of the passed frequencies dominates (K ≤ 0.1 here);
// for K → ∞, W → H, i.e. P tends to a blurred q, and the distance grows again.
TEST_CASE("wiener: a larger K gives a smoother P, closer to T'/a") {
    const std::size_t n = 64;
    const prodeb::Image t = texture(n, n, 9);
    const prodeb::Image ts = [&] {
        prodeb::Image r = t;
        for (std::size_t i = 0; i < r.size(); ++i) r[i] *= 0.75f;
        return r;
    }();
    const prodeb::Image sig = constant(n, n, 1.2f);
    const prodeb::Image a = constant(n, n, 0.8f);
    const prodeb::Image q = quotient(ts, a);
    double prev_grad = 1e300, prev_dist = 1e300;
    for (double K : {1e-4, 1e-3, 1e-2, 1e-1, 1.0}) {
        CAPTURE(K);
        prodeb::WienerOptions o;
        o.tile = 32;
        o.K = K;
        o.unit_dc_gain = true;  // the literal filter also shrinks P towards 0 as K grows
        const prodeb::Image p = prodeb::wiener_precondition(ts, sig, a, o);
        const double g = gradient_energy(p), d = mse_interior(p, q, 0);
        CHECK(g < prev_grad);
        if (K <= 0.1) CHECK(d < prev_dist);
        prev_grad = g;
        prev_dist = d;
    }
}

TEST_CASE("wiener: K = 0 (pseudo-inverse) and extreme sigma stay finite and bounded") {
    const prodeb::Image t = texture(48, 40, 3);
    const prodeb::Image a = constant(48, 40, 0.9f);
    for (float s : {0.0f, 0.5f, 2.0f, 20.0f, 1000.0f})
        for (double K : {0.0, 0.01}) {
            CAPTURE(s);
            CAPTURE(K);
            prodeb::WienerOptions o;
            o.tile = 32;
            o.K = K;
            const prodeb::Image p = prodeb::wiener_precondition(t, constant(48, 40, s), a, o);
            CHECK(all_in_unit_range(p));
        }
    // The inverse filter at σ = 0 is the identity.
    prodeb::WienerOptions o;
    o.K = 0.0;
    const prodeb::Image t2 = uniform(20, 20, 0.0, 0.85, 4);
    CHECK(max_abs_diff(prodeb::wiener_precondition(t2, constant(20, 20, 0.0f), constant(20, 20, 0.9f), o), quotient(t2, constant(20, 20, 0.9f))) < 1e-6);
    // Varying σ up to 20 with the default options.
    const prodeb::Image p = prodeb::wiener_precondition(t, uniform(48, 40, 0.0, 20.0, 8), a);
    CHECK(all_in_unit_range(p));
}

TEST_CASE("wiener: results do not depend on the thread count") {
    const prodeb::Image t = texture(150, 170, 21);
    const prodeb::Image sig = uniform(150, 170, 0.0, 3.0, 22);
    const prodeb::Image a = uniform(150, 170, 0.75, 1.0, 23);
    prodeb::WienerOptions o;
    o.tile = 16;
    prodeb::set_num_threads(1);
    const prodeb::Image p1 = prodeb::wiener_precondition(t, sig, a, o);
    prodeb::set_num_threads(2);
    const prodeb::Image p2 = prodeb::wiener_precondition(t, sig, a, o);
    prodeb::set_num_threads(3);
    const prodeb::Image p3 = prodeb::wiener_precondition(t, sig, a, o);
    prodeb::set_num_threads(0);
    CHECK(max_abs_diff(p1, p2) == 0.0);
    CHECK(max_abs_diff(p1, p3) == 0.0);
}

TEST_CASE("wiener: invalid arguments and data are rejected") {
    const std::size_t h = 8, w = 10;
    const prodeb::Image t = uniform(h, w, 0.0, 0.7, 1), sig = constant(h, w, 1.0f), a = constant(h, w, 0.9f);
    auto run = [&](const prodeb::Image& tt, const prodeb::Image& ss, const prodeb::Image& aa, prodeb::WienerOptions o = {}) {
        return prodeb::wiener_precondition(tt, ss, aa, o);
    };
    auto with = [](prodeb::Image img, std::size_t i, float v) { img[i] = v; return img; };
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    // Sizes.
    CHECK_THROWS_AS(run(t, constant(h, w + 1, 1.0f), a), std::invalid_argument);
    CHECK_THROWS_AS(run(t, sig, constant(h + 1, w, 0.9f)), std::invalid_argument);
    CHECK_THROWS_AS(run(prodeb::Image(), prodeb::Image(), prodeb::Image()), std::invalid_argument);
    // Options.
    for (std::size_t tile : {0u, 1u, 2u, 3u, 7u, 4098u, 8192u}) {
        prodeb::WienerOptions o;
        o.tile = tile;
        CAPTURE(tile);
        CHECK_THROWS_AS(run(t, sig, a, o), std::invalid_argument);
    }
    for (double K : {-1e-9, double(nan), double(inf), -double(inf)}) {
        prodeb::WienerOptions o;
        o.K = K;
        CHECK_THROWS_AS(run(t, sig, a, o), std::invalid_argument);
    }
    // Data.
    CHECK_THROWS_AS(run(with(t, 5, nan), sig, a), std::domain_error);
    CHECK_THROWS_AS(run(with(t, 5, inf), sig, a), std::domain_error);
    CHECK_THROWS_AS(run(t, with(sig, 3, nan), a), std::domain_error);
    CHECK_THROWS_AS(run(t, with(sig, 3, -0.5f), a), std::domain_error);
    CHECK_THROWS_AS(run(t, with(sig, 3, 1e6f), a), std::domain_error);
    CHECK_THROWS_AS(run(t, sig, with(a, 7, nan)), std::domain_error);
    CHECK_THROWS_AS(run(t, sig, with(a, 7, 0.0f)), std::domain_error);
    CHECK_THROWS_AS(run(t, sig, with(a, 7, -1.0f)), std::domain_error);
    CHECK_THROWS_AS(run(with(t, 2, 1e10f), sig, with(a, 2, 1e-35f)), std::domain_error);  // T'/a overflows
    CHECK_THROWS_AS(prodeb::wiener_otf(-1.0, 16), std::invalid_argument);
    CHECK_THROWS_AS(prodeb::wiener_otf(1.0, 5), std::invalid_argument);
    // Messages start with "prodeb: ".
    try {
        prodeb::WienerOptions o;
        o.tile = 5;
        run(t, sig, a, o);
        FAIL("no exception");
    } catch (const std::invalid_argument& e) {
        CHECK(std::string(e.what()).rfind("prodeb: wiener_precondition: tile", 0) == 0);
    }
}
}  // namespace test_wiener
