// SPDX-License-Identifier: MIT
// prodeb — the Wiener pre-conditioning baseline (paper ref. 8, docs/design.md §4).
//
// P = blend_t( w_t · clip[0,1]( IDFT( W_σt · DFT(q_t) ) ) ),   q = T'/a,
// W = c·conj(H)/(|H|² + K),  c = 1 (the default: docs/design.md §4 literally)  or  c = (|H(0)|² + K)/H(0)  (unit_dc_gain).
//
// Tiling: tiles of T×T (T even, default 64) on a grid of step T/2 (50% overlap); tile i of a
// dimension covers pixels [i·T/2 − T/2, i·T/2 + T/2), i = 0 … (n−1)/(T/2) + 1, so every pixel of the
// image lies in exactly two tiles per dimension. Pixels outside the image (the border tiles, and
// every tile of an image smaller than a tile) are the image reflected half-sample-symmetrically
// (…c b a | a b c … c b a | a b c…, repeated as often as needed), so any size ≥ 1×1 works.
// Window: w(t) = sin²(π(t + ½)/T), t < T; since w(t) + w(t + T/2) = 1, the 2-D windows w(y)w(x)
// sum to 1 at every pixel (a partition of unity, also at the borders); the blend still divides by
// the summed weights, so rounding cannot bias it.
//
// Each tile uses the OTF of the σ at its centre pixel (row i·T/2, column j·T/2 of the image,
// reflected like the data when outside): H = DFT of the discrete Gaussian of docs/design.md §3,
// g(d) = exp(−d²/2σ²), square window |d| ≤ r = ceil(3σ), normalised to sum 1, placed circularly
// centred at the origin of a T×T array (taps beyond the tile wrap around and add). It is
// separable and even, so H(u,v) = h(u)·h(v) is real (wiener_otf returns h). σ = 0 gives H = 1.
//
// The default is docs/design.md §4's literal filter conj(H)/(|H|²+K), so that figures agree with any other
// implementation of §4. It darkens every flat region by 1/(1+K): σ = 0 gives q/(1+K), not q. The
// option unit_dc_gain scales the filter by c so that its DC gain is exactly 1: then σ = 0 is the
// identity (P = T'/a) and a larger K moves W towards H (smoother) instead of towards 0.
//
// K = 0 is the (pseudo-)inverse filter 1/H. Frequencies where |H|² + K < 1e-20 (only possible for
// K < 1e-20 and |H| < 1e-10, where a gain above 1e10 would only amplify rounding noise) are dropped:
// W = 0, the K → 0 limit of conj(H)/(|H|²+K) at H = 0. So |W| ≤ 1e10, nothing overflows and the
// output is always finite and in [0, 1]. σ is accepted up to max_blur_sigma (as for the blur).
//
// Computation: tiles are transformed two at a time in double (tile a as the real part, tile b as
// the imaginary part of one complex FFT; both filters are real and even, so the two results come
// back as the real and imaginary parts). Threads take whole rows of tiles: first the even tile
// rows (which never overlap each other), then the odd ones; every pixel therefore receives its
// contributions in the same order whatever the thread count (bit-identical results).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/fft.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/gaussian_taps.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

/// Options of wiener_precondition.
struct WienerOptions {
    std::size_t tile = 64;     ///< tile side T: an even number in [4, wiener_max_tile]
    double K = 0.01;           ///< noise-to-signal constant: finite and ≥ 0 (0: pseudo-inverse filter)
    bool unit_dc_gain = false;  ///< false: literal conj(H)/(|H|²+K) (docs/design.md §4); true: scaled to DC gain 1 (σ = 0 → identity)
};

/// Largest accepted tile side (a T×T tile of complex doubles is 16·T² bytes per thread).
inline constexpr std::size_t wiener_max_tile = 4096;

namespace detail {

inline void check_wiener_tile(std::size_t tile, const char* what) {
    if (tile < 4 || tile % 2 != 0 || tile > wiener_max_tile)
        throw std::invalid_argument(std::string("prodeb: ") + what + ": tile must be an even number in [4, " + std::to_string(wiener_max_tile) +
                                    "], got " + std::to_string(tile));
}

/// Half-sample-symmetric reflection of index i into [0, n) (period 2n, any i).
inline std::size_t reflect_index(std::ptrdiff_t i, std::size_t n) {
    const std::ptrdiff_t p = 2 * static_cast<std::ptrdiff_t>(n);
    std::ptrdiff_t m = i % p;
    if (m < 0) m += p;
    return static_cast<std::size_t>(m < static_cast<std::ptrdiff_t>(n) ? m : p - 1 - m);
}

/// |H|² + K below this is treated as H = 0 (W = 0).
inline constexpr double wiener_min_denominator = 1e-20;

}  // namespace detail

/// Number of tiles along a dimension of n ≥ 1 pixels: (n−1)/(T/2) + 2.
inline std::size_t wiener_tile_count(std::size_t n, std::size_t tile) {
    detail::check_wiener_tile(tile, "wiener_tile_count");
    if (n == 0) throw std::invalid_argument("prodeb: wiener_tile_count: the dimension must be >= 1");
    return (n - 1) / (tile / 2) + 2;
}

/// First pixel of tile i along a dimension: i·T/2 − T/2 (negative for i = 0).
inline std::ptrdiff_t wiener_tile_start(std::size_t i, std::size_t tile) {
    return static_cast<std::ptrdiff_t>(i * (tile / 2)) - static_cast<std::ptrdiff_t>(tile / 2);
}

/// The 1-D window w(t) = sin²(π(t + ½)/T), t < T.
inline std::vector<double> wiener_window(std::size_t tile) {
    detail::check_wiener_tile(tile, "wiener_window");
    constexpr double pi = 3.14159265358979323846;
    std::vector<double> w(tile);
    for (std::size_t t = 0; t < tile; ++t) {
        const double s = std::sin(pi * (static_cast<double>(t) + 0.5) / static_cast<double>(tile));
        w[t] = s * s;
    }
    return w;
}

/// Σ over the tiles covering each pixel of a dimension of the window value there (the 1-D factor
/// of the blend's normaliser; 1 up to rounding).
inline std::vector<double> wiener_window_coverage(std::size_t n, std::size_t tile) {
    const std::size_t count = wiener_tile_count(n, tile);
    const std::vector<double> w = wiener_window(tile);
    std::vector<double> cov(n, 0.0);
    for (std::size_t i = 0; i < count; ++i) {
        const std::ptrdiff_t s = wiener_tile_start(i, tile);
        for (std::size_t t = 0; t < tile; ++t) {
            const std::ptrdiff_t p = s + static_cast<std::ptrdiff_t>(t);
            if (p >= 0 && p < static_cast<std::ptrdiff_t>(n)) cov[static_cast<std::size_t>(p)] += w[t];
        }
    }
    return cov;
}

/// h(u), u < T: the 1-D DFT of the normalised discrete Gaussian of docs/design.md §3 for σ, placed
/// circularly centred at 0 in a length-T array (real because the kernel is even). The tile OTF is
/// H(u,v) = h(u)·h(v). σ = 0 gives h = 1. σ must be finite and in [0, max_blur_sigma].
inline std::vector<double> wiener_otf(double sigma, std::size_t tile) {
    detail::check_wiener_tile(tile, "wiener_otf");
    if (!std::isfinite(sigma) || sigma < 0.0 || sigma > max_blur_sigma)
        throw std::invalid_argument("prodeb: wiener_otf: sigma " + std::to_string(sigma) + " must be finite and in [0, " + std::to_string(max_blur_sigma) + "]");
    std::vector<double> h(tile, 1.0);
    if (sigma == 0.0) return h;
    const long r = static_cast<long>(std::ceil(3.0 * sigma));
    std::vector<double> g(static_cast<std::size_t>(r) + 1);
    double z = 0.0;
    for (long d = 0; d <= r; ++d) {
        g[static_cast<std::size_t>(d)] = std::exp(-static_cast<double>(d * d) / (2.0 * sigma * sigma));
        z += d == 0 ? g[0] : 2.0 * g[static_cast<std::size_t>(d)];
    }
    // Fold the taps into the tile (circular placement; wide kernels wrap and add).
    const long T = static_cast<long>(tile);
    std::vector<double> k(tile, 0.0);
    for (long d = -r; d <= r; ++d) k[static_cast<std::size_t>(((d % T) + T) % T)] += g[static_cast<std::size_t>(std::labs(d))] / z;
    constexpr double two_pi = 6.283185307179586476925286766559;
    std::vector<double> c(tile);
    for (std::size_t t = 0; t < tile; ++t) c[t] = std::cos(two_pi * static_cast<double>(t) / static_cast<double>(tile));
    for (std::size_t u = 0; u < tile; ++u) {
        double s = 0.0;
        for (std::size_t t = 0, e = 0; t < tile; ++t, e = e + u >= tile ? e + u - tile : e + u) s += k[t] * c[e];  // e = u·t mod T
        h[u] = s;
    }
    return h;
}

namespace detail {

/// The real, even T×T Wiener filter for σ (row-major, frequency (u, v) at u·T + v).
inline std::vector<double> wiener_filter(double sigma, const WienerOptions& opt) {
    const std::size_t T = opt.tile;
    const std::vector<double> h = wiener_otf(sigma, T);
    const double h00 = h[0] * h[0];
    const double c = opt.unit_dc_gain ? (h00 * h00 + opt.K) / h00 : 1.0;
    std::vector<double> w(T * T);
    for (std::size_t u = 0; u < T; ++u)
        for (std::size_t v = 0; v < T; ++v) {
            const double H = h[u] * h[v];
            const double den = H * H + opt.K;
            w[u * T + v] = den < wiener_min_denominator ? 0.0 : c * H / den;
        }
    return w;
}

/// Per-thread buffers and a small cache of filters (neighbouring tiles often share σ).
class WienerWorkspace {
public:
    WienerWorkspace(const FftPlan2D<double>& plan, const WienerOptions& opt)
        : opt_(opt), z(plan.size()), y(plan.size()), scratch(plan.scratch_size()) {}

    /// The filter for σ; `keep` (a pointer from an earlier call) is never evicted.
    const std::vector<double>* filter(float sigma, const std::vector<double>* keep = nullptr) {
        for (Entry& e : cache_)
            if (e.valid && e.sigma == sigma) return &e.w;
        if (&cache_[next_].w == keep) next_ = (next_ + 1) % cache_size;
        Entry& e = cache_[next_];
        next_ = (next_ + 1) % cache_size;
        e.sigma = sigma;
        e.valid = true;
        e.w = wiener_filter(static_cast<double>(sigma), opt_);
        return &e.w;
    }

private:
    static constexpr std::size_t cache_size = 4;
    struct Entry {
        float sigma = 0.0f;
        bool valid = false;
        std::vector<double> w;
    };
    const WienerOptions& opt_;
    Entry cache_[cache_size];
    std::size_t next_ = 0;

public:
    std::vector<std::complex<double>> z, y, scratch;
};

}  // namespace detail

/// Wiener pre-conditioning: the projector image P ∈ [0, 1] for the scaled target T' given the
/// σ-map (pixels) and the attenuation a = 1/Ri² (see the top of this file for the method).
/// Throws std::invalid_argument for mismatched or empty images or bad options (tile not an even
/// number in [4, 4096], K negative or not finite), std::domain_error for NaN/Inf data, σ < 0 or
/// σ > max_blur_sigma, a ≤ 0, or a T'/a that overflows float.
inline Image wiener_precondition(const Image& target_scaled, const Image& sigma, const Image& atten, const WienerOptions& opt = {}) {
    const std::string what = "wiener_precondition";
    detail::check_wiener_tile(opt.tile, what.c_str());
    if (!std::isfinite(opt.K) || opt.K < 0.0)
        throw std::invalid_argument("prodeb: " + what + ": K = " + std::to_string(opt.K) + " must be finite and >= 0");
    if (target_scaled.empty()) throw std::invalid_argument("prodeb: " + what + ": the target is empty");
    require_same_size(target_scaled, sigma, what + ": target and sigma map");
    require_same_size(target_scaled, atten, what + ": target and attenuation map");
    check_finite(target_scaled, what + ": target");
    detail::validate_sigma_map(sigma, what);
    check_finite(atten, what + ": attenuation map");
    const std::size_t H = target_scaled.height(), W = target_scaled.width();
    Image q(H, W);
    for (std::size_t i = 0; i < q.size(); ++i) {
        if (!(atten[i] > 0.0f))
            throw std::domain_error("prodeb: " + what + ": attenuation map value " + std::to_string(atten[i]) + " at " + detail::pixel_position(i, W) +
                                    " must be > 0");
        q[i] = target_scaled[i] / atten[i];
        if (!std::isfinite(q[i]))
            throw std::domain_error("prodeb: " + what + ": target / attenuation overflows at " + detail::pixel_position(i, W));
    }

    const std::size_t T = opt.tile, half = T / 2;
    const std::size_t ny = wiener_tile_count(H, T), nx = wiener_tile_count(W, T);
    // Reflected source index of every extended coordinate e = pixel + T/2, e < (tiles + 1)·T/2.
    std::vector<std::size_t> ry((ny + 1) * half), rx((nx + 1) * half);
    for (std::size_t e = 0; e < ry.size(); ++e) ry[e] = detail::reflect_index(static_cast<std::ptrdiff_t>(e) - static_cast<std::ptrdiff_t>(half), H);
    for (std::size_t e = 0; e < rx.size(); ++e) rx[e] = detail::reflect_index(static_cast<std::ptrdiff_t>(e) - static_cast<std::ptrdiff_t>(half), W);
    const std::vector<double> win = wiener_window(T);
    const std::vector<double> cov_y = wiener_window_coverage(H, T), cov_x = wiener_window_coverage(W, T);
    const double w_flat = opt.unit_dc_gain ? 1.0 : 1.0 / (1.0 + opt.K);  // the filter for σ = 0
    const FftPlan2D<double> plan(T, T);
    Image acc(H, W, 0.0f);

    // Adds win(i)·win(j)·clip(r(i,j)) of the tile at tile coordinates (iy, ix) to acc.
    auto blend = [&](std::size_t iy, std::size_t ix, auto&& value_at) {
        const std::ptrdiff_t ys = wiener_tile_start(iy, T), xs = wiener_tile_start(ix, T);
        const std::size_t i0 = ys < 0 ? static_cast<std::size_t>(-ys) : 0, j0 = xs < 0 ? static_cast<std::size_t>(-xs) : 0;
        const std::size_t i1 = std::min(T, static_cast<std::size_t>(static_cast<std::ptrdiff_t>(H) - ys));
        const std::size_t j1 = std::min(T, static_cast<std::size_t>(static_cast<std::ptrdiff_t>(W) - xs));
        for (std::size_t i = i0; i < i1; ++i) {
            float* out = acc.row(static_cast<std::size_t>(ys + static_cast<std::ptrdiff_t>(i)));
            for (std::size_t j = j0; j < j1; ++j) {
                const double r = std::clamp(value_at(i, j), 0.0, 1.0);
                out[static_cast<std::size_t>(xs + static_cast<std::ptrdiff_t>(j))] += static_cast<float>(win[i] * win[j] * r);
            }
        }
    };
    auto centre_sigma = [&](std::size_t iy, std::size_t ix) { return sigma(ry[iy * half + half], rx[ix * half + half]); };

    auto tile_row = [&](std::size_t iy, detail::WienerWorkspace& ws) {
        const std::size_t ey = iy * half;  // extended row of the tile's first pixel
        for (std::size_t ix = 0; ix < nx; ix += 2) {
            const bool pair = ix + 1 < nx;
            const float sa = centre_sigma(iy, ix), sb = pair ? centre_sigma(iy, ix + 1) : 0.0f;
            const std::size_t exa = ix * half, exb = (ix + 1) * half;
            auto qa = [&](std::size_t i, std::size_t j) { return static_cast<double>(q(ry[ey + i], rx[exa + j])); };
            auto qb = [&](std::size_t i, std::size_t j) { return static_cast<double>(q(ry[ey + i], rx[exb + j])); };
            if (sa == 0.0f && sb == 0.0f) {  // H = 1: W is a constant, no transform needed
                blend(iy, ix, [&](std::size_t i, std::size_t j) { return w_flat * qa(i, j); });
                if (pair) blend(iy, ix + 1, [&](std::size_t i, std::size_t j) { return w_flat * qb(i, j); });
                continue;
            }
            for (std::size_t i = 0; i < T; ++i)
                for (std::size_t j = 0; j < T; ++j) ws.z[i * T + j] = {qa(i, j), pair ? qb(i, j) : 0.0};
            plan.forward(ws.z.data(), ws.scratch.data());
            // Y = Wa·A + i·Wb·B with A, B the spectra of the real and imaginary parts:
            // Y[k] = ½(Wa+Wb)[k]·Z[k] + ½(Wa−Wb)[k]·conj(Z[−k]).
            const std::vector<double>* pa = ws.filter(sa);
            const std::vector<double>* pb = ws.filter(sb, pa);
            const std::vector<double>& fa = *pa;
            const std::vector<double>& fb = *pb;
            // Through the (re, im) double arrays std::complex guarantees: building std::complex
            // values here costs a store-forwarding stall per element.
            const double* zd = reinterpret_cast<const double*>(ws.z.data());
            double* yd = reinterpret_cast<double*>(ws.y.data());
            for (std::size_t u = 0; u < T; ++u) {
                const std::size_t nu = u == 0 ? 0 : T - u;
                for (std::size_t v = 0; v < T; ++v) {
                    const std::size_t k = u * T + v, nk = nu * T + (v == 0 ? 0 : T - v);
                    const double s = 0.5 * (fa[k] + fb[k]), d = 0.5 * (fa[k] - fb[k]);
                    yd[2 * k] = s * zd[2 * k] + d * zd[2 * nk];
                    yd[2 * k + 1] = s * zd[2 * k + 1] - d * zd[2 * nk + 1];
                }
            }
            plan.inverse(ws.y.data(), ws.scratch.data());
            blend(iy, ix, [&](std::size_t i, std::size_t j) { return ws.y[i * T + j].real(); });
            if (pair) blend(iy, ix + 1, [&](std::size_t i, std::size_t j) { return ws.y[i * T + j].imag(); });
        }
    };

    for (std::size_t parity = 0; parity < 2; ++parity) {
        const std::size_t rows = (ny - parity + 1) / 2;  // tile rows parity, parity + 2, … < ny
        parallel_for(rows, [&](std::size_t b, std::size_t e) {
            detail::WienerWorkspace ws(plan, opt);
            for (std::size_t r = b; r < e; ++r) tile_row(parity + 2 * r, ws);
        });
    }

    for (std::size_t y = 0; y < H; ++y) {
        float* p = acc.row(y);
        for (std::size_t x = 0; x < W; ++x)
            p[x] = static_cast<float>(std::clamp(static_cast<double>(p[x]) / (cov_y[y] * cov_x[x]), 0.0, 1.0));
    }
    return acc;
}

PRODEB_END_NAMESPACE
