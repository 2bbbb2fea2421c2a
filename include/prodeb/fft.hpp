// SPDX-License-Identifier: MIT
// prodeb — a small complex FFT: mixed radix (4, 2, 3, 5, generic 7…13) and Bluestein for the rest.
//
// Conventions (the same in 1-D and 2-D):
//   forward  X[k] = Σ_j x[j]·exp(−2πi·jk/n)            (unnormalised)
//   inverse  x[j] = (1/n)·Σ_k X[k]·exp(+2πi·jk/n)      (scaled by 1/n, so inverse(forward(x)) = x)
// In 2-D, n = rows·cols and the transform runs along rows, then along columns.
//
// A plan (FftPlan, FftPlan2D) precomputes the factorisation and every twiddle once; it is immutable,
// so one plan may be shared by many threads as long as each passes its own scratch buffer
// (scratch_size() elements). The vector overloads allocate their scratch themselves.
//
// Algorithm: a self-sorting (Stockham) decimation-in-frequency pass per factor, ping-ponging
// between the data and the scratch buffer, so no bit reversal is needed. Lengths whose prime
// factors are all ≤ 13 use these passes; any other length (a prime like 17 or 1009, or 2·37)
// uses Bluestein's chirp-z algorithm: a circular convolution of power-of-two length M ≥ 2n − 1
// computed with the radix passes. Twiddles and chirps are computed in long double from exactly
// reduced integer angles, then rounded to T once.
//
// Batched layout: `count` transforms interleaved, element e of transform b at x[e·count + b].
// The innermost loops then run over b with one twiddle, which the compiler vectorises; the 2-D
// transform uses it for both directions (rows through a transpose).
//
// Accuracy (tests/test_fft.cpp, against a naive DFT in double): relative L2 error below 1e-12 in
// double and below 1e-5 in float for every length tested (1…64, 74, 97, 100, 128, 243, 256, 1000,
// 1001, 1009); measured worst cases 3.9e-16 (double) and 2.2e-7 (float), both at n = 1009 (Bluestein).
#pragma once

#include "prodeb/config.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE

namespace detail::fft {

/// Largest prime handled by a generic radix pass; lengths with a larger prime factor use Bluestein.
inline constexpr std::size_t max_generic_radix = 13;
/// Largest accepted transform length (keeps k² mod 2n exact in 64-bit integers).
inline constexpr std::size_t max_length = std::size_t(1) << 31;

// Complex products written out: std::complex's operator* calls a NaN-recovering library routine
// (__muldc3) unless -ffast-math, which is much slower and blocks vectorisation.
template <class T>
inline std::complex<T> cmul(std::complex<T> a, std::complex<T> b) noexcept {
    return {a.real() * b.real() - a.imag() * b.imag(), a.real() * b.imag() + a.imag() * b.real()};
}

/// exp(−2πi·k/n) (forward sign), from the exactly reduced k mod n.
inline std::complex<long double> unit_root(std::uint64_t k, std::uint64_t n) {
    constexpr long double two_pi = 6.283185307179586476925286766559005768L;
    k %= n;
    // Fold into [0, n/2] so the argument of cos/sin stays small (better rounding).
    const bool upper = 2 * k > n;
    const std::uint64_t kk = upper ? n - k : k;
    const long double a = two_pi * static_cast<long double>(kk) / static_cast<long double>(n);
    const long double c = std::cos(a), s = std::sin(a);
    return {c, upper ? s : -s};
}

template <class T>
inline std::complex<T> to(std::complex<long double> z) { return {static_cast<T>(z.real()), static_cast<T>(z.imag())}; }

/// Factors of n in the order the passes use them (4s, 2, 3s, 5s, then 7, 11, 13); returns false
/// if n has a prime factor above max_generic_radix.
inline bool factorize(std::size_t n, std::vector<std::size_t>& out) {
    out.clear();
    while (n % 4 == 0) { out.push_back(4); n /= 4; }
    if (n % 2 == 0) { out.push_back(2); n /= 2; }
    for (std::size_t p = 3; p <= max_generic_radix; p += 2)
        while (n % p == 0) { out.push_back(p); n /= p; }
    return n == 1;
}

inline std::size_t next_pow2(std::size_t n) {
    std::size_t m = 1;
    while (m < n) m <<= 1;
    return m;
}

// Butterflies work on (re, im) pairs of a plain T array (std::complex guarantees that layout):
// written this way the compiler vectorises the loop over interleaved transforms with full-width
// vectors, which it does not do through std::complex values.
template <class T>
struct cx {
    T r, i;
};
template <class T>
inline cx<T> operator+(cx<T> a, cx<T> b) noexcept { return {a.r + b.r, a.i + b.i}; }
template <class T>
inline cx<T> operator-(cx<T> a, cx<T> b) noexcept { return {a.r - b.r, a.i - b.i}; }
template <class T>
inline cx<T> operator*(T s, cx<T> a) noexcept { return {s * a.r, s * a.i}; }
template <class T>
inline cx<T> mul(cx<T> a, cx<T> b) noexcept { return {a.r * b.r - a.i * b.i, a.r * b.i + a.i * b.r}; }
template <class T>
inline cx<T> mul_neg_i(cx<T> a) noexcept { return {a.i, -a.r}; }  // a·(−i)
template <class T>
inline cx<T> ld(const T* p, std::size_t k) noexcept { return {p[2 * k], p[2 * k + 1]}; }
template <class T>
inline void st(T* p, std::size_t k, cx<T> v) noexcept { p[2 * k] = v.r; p[2 * k + 1] = v.i; }

/// One Stockham DIF pass of radix ip over `count` interleaved transforms:
///   ch[i, k, j] = tw[j, i] · Σ_m cc[i, m, k] · ω_ip^{jm},   i < ido, k < l1, j, m < ip,
/// with cc[i, m, k] at complex index (i + ido·(m + ip·k))·count, ch[i, k, j] at (i + ido·(k + l1·j))·count,
/// tw[j, i] = W_n^{j·l1·i} and ω_ip = exp(−2πi/ip). cc, ch: interleaved (re, im) arrays.
template <class T>
void radix_pass(std::size_t ip, std::size_t l1, std::size_t ido, std::size_t count, const T* cc, T* ch, const cx<T>* tw, const cx<T>* roots) {
    using C = cx<T>;
    const std::size_t in_m = ido * count;        // cc stride between m (complex elements)
    const std::size_t out_j = ido * l1 * count;  // ch stride between j
    for (std::size_t k = 0; k < l1; ++k) {
        for (std::size_t i = 0; i < ido; ++i) {
            const T* a = cc + 2 * (i + ido * ip * k) * count;
            T* y = ch + 2 * (i + ido * k) * count;
            if (ip == 4) {
                const C w1 = tw[ido + i], w2 = tw[2 * ido + i], w3 = tw[3 * ido + i];
                for (std::size_t b = 0; b < count; ++b) {
                    const C a0 = ld(a, b), a1 = ld(a, in_m + b), a2 = ld(a, 2 * in_m + b), a3 = ld(a, 3 * in_m + b);
                    const C t0 = a0 + a2, t1 = a0 - a2, t2 = a1 + a3, t3 = mul_neg_i(a1 - a3);
                    st(y, b, t0 + t2);
                    st(y, out_j + b, mul(t1 + t3, w1));
                    st(y, 2 * out_j + b, mul(t0 - t2, w2));
                    st(y, 3 * out_j + b, mul(t1 - t3, w3));
                }
            } else if (ip == 2) {
                const C w1 = tw[ido + i];
                for (std::size_t b = 0; b < count; ++b) {
                    const C a0 = ld(a, b), a1 = ld(a, in_m + b);
                    st(y, b, a0 + a1);
                    st(y, out_j + b, mul(a0 - a1, w1));
                }
            } else if (ip == 3) {
                const T c = T(-0.5), s = static_cast<T>(-0.866025403784438646763723170752936183L);  // ω₃ = c + i·s
                const C w1 = tw[ido + i], w2 = tw[2 * ido + i];
                for (std::size_t b = 0; b < count; ++b) {
                    const C a0 = ld(a, b), a1 = ld(a, in_m + b), a2 = ld(a, 2 * in_m + b);
                    const C t = a1 + a2, d = a1 - a2;
                    const C m = a0 + c * t;
                    const C r{-s * d.i, s * d.r};  // i·s·d
                    st(y, b, a0 + t);
                    st(y, out_j + b, mul(m + r, w1));
                    st(y, 2 * out_j + b, mul(m - r, w2));
                }
            } else if (ip == 5) {
                const T c1 = static_cast<T>(0.309016994374947424102293417182819059L);   // cos 2π/5
                const T c2 = static_cast<T>(-0.809016994374947424102293417182819059L);  // cos 4π/5
                const T s1 = static_cast<T>(0.951056516295153572116439333379382143L);   // sin 2π/5
                const T s2 = static_cast<T>(0.587785252292473129168705954639072769L);   // sin 4π/5
                const C w1 = tw[ido + i], w2 = tw[2 * ido + i], w3 = tw[3 * ido + i], w4 = tw[4 * ido + i];
                for (std::size_t b = 0; b < count; ++b) {
                    const C a0 = ld(a, b), a1 = ld(a, in_m + b), a2 = ld(a, 2 * in_m + b), a3 = ld(a, 3 * in_m + b), a4 = ld(a, 4 * in_m + b);
                    const C t1 = a1 + a4, t2 = a2 + a3, d1 = a1 - a4, d2 = a2 - a3;
                    const C m1 = a0 + c1 * t1 + c2 * t2, m2 = a0 + c2 * t1 + c1 * t2;
                    const C r1 = mul_neg_i(s1 * d1 + s2 * d2), r2 = mul_neg_i(s2 * d1 - s1 * d2);  // −i·(…)
                    st(y, b, a0 + t1 + t2);
                    st(y, out_j + b, mul(m1 + r1, w1));
                    st(y, 4 * out_j + b, mul(m1 - r1, w4));
                    st(y, 2 * out_j + b, mul(m2 + r2, w2));
                    st(y, 3 * out_j + b, mul(m2 - r2, w3));
                }
            } else {
                // Generic odd prime radix (≤ max_generic_radix): direct O(ip²) DFT of the ip inputs.
                for (std::size_t b = 0; b < count; ++b) {
                    C in[max_generic_radix];
                    for (std::size_t m = 0; m < ip; ++m) in[m] = ld(a, m * in_m + b);
                    for (std::size_t j = 0; j < ip; ++j) {
                        C s = in[0];
                        std::size_t e = 0;
                        for (std::size_t m = 1; m < ip; ++m) {
                            e += j;
                            if (e >= ip) e -= ip;
                            s = s + mul(in[m], roots[e]);
                        }
                        st(y, j * out_j + b, j == 0 ? s : mul(s, tw[j * ido + i]));
                    }
                }
            }
        }
    }
}

}  // namespace detail::fft

/// A 1-D complex FFT plan of length n ≥ 1 (see the conventions at the top of this file).
template <class T>
class FftPlan {
    static_assert(std::is_floating_point_v<T>, "FftPlan<T>: T must be float, double or long double");

public:
    using value_type = T;
    using complex_type = std::complex<T>;

    /// Throws std::invalid_argument for n = 0 or n > 2^31.
    explicit FftPlan(std::size_t n) : n_(n) {
        if (n == 0) throw std::invalid_argument("prodeb: FftPlan: length must be >= 1");
        if (n > detail::fft::max_length)
            throw std::invalid_argument("prodeb: FftPlan: length " + std::to_string(n) + " exceeds the maximum " + std::to_string(detail::fft::max_length));
        if (detail::fft::factorize(n, factors_)) build_radix();
        else build_bluestein();
    }

    std::size_t size() const noexcept { return n_; }
    /// True when the length has a prime factor above 13 and the plan uses Bluestein's algorithm.
    bool uses_bluestein() const noexcept { return bluestein_ != nullptr; }
    /// The radices of the mixed-radix passes, in order (empty for n = 1 or a Bluestein plan).
    const std::vector<std::size_t>& factors() const noexcept { return factors_; }
    /// Scratch elements forward()/inverse() need for `count` interleaved transforms.
    std::size_t scratch_size(std::size_t count = 1) const noexcept {
        return bluestein_ ? bluestein_->m + bluestein_->sub.scratch_size(1) : n_ * count;
    }

    /// In-place forward transform of `count` interleaved transforms (element e of transform b at
    /// x[e·count + b]); `scratch` holds scratch_size(count) elements and must not overlap x.
    void forward(complex_type* x, complex_type* scratch, std::size_t count = 1) const {
        if (count == 0) return;
        if (bluestein_) { for (std::size_t b = 0; b < count; ++b) bluestein_forward(x + b, count, scratch); return; }
        complex_type* src = x;
        complex_type* dst = scratch;
        for (const Stage& st : stages_) {
            detail::fft::radix_pass(st.ip, st.l1, st.ido, count, reinterpret_cast<const T*>(src), reinterpret_cast<T*>(dst), tw_.data() + st.tw_offset,
                                    roots_.data() + st.root_offset);
            std::swap(src, dst);
        }
        if (src != x) std::copy(src, src + n_ * count, x);
    }

    /// In-place inverse transform (scaled by 1/n) with the same layout as forward().
    void inverse(complex_type* x, complex_type* scratch, std::size_t count = 1) const {
        // inverse(X) = conj(forward(conj(X)))/n.
        const std::size_t total = n_ * count;
        for (std::size_t i = 0; i < total; ++i) x[i] = std::conj(x[i]);
        forward(x, scratch, count);
        const T inv = T(1) / static_cast<T>(n_);
        for (std::size_t i = 0; i < total; ++i) x[i] = complex_type(x[i].real() * inv, -x[i].imag() * inv);
    }

    /// Convenience: returns forward(x). Throws std::invalid_argument if x.size() != size().
    std::vector<complex_type> forward(std::vector<complex_type> x) const {
        check_size(x.size(), "forward");
        std::vector<complex_type> s(scratch_size());
        forward(x.data(), s.data());
        return x;
    }
    /// Convenience: returns inverse(X) (scaled by 1/n).
    std::vector<complex_type> inverse(std::vector<complex_type> x) const {
        check_size(x.size(), "inverse");
        std::vector<complex_type> s(scratch_size());
        inverse(x.data(), s.data());
        return x;
    }
    /// Real-input convenience: the full n-bin spectrum of a real signal (X[n−k] = conj X[k]).
    std::vector<complex_type> forward_real(const std::vector<T>& x) const {
        check_size(x.size(), "forward_real");
        return forward(std::vector<complex_type>(x.begin(), x.end()));
    }
    /// Real part of inverse(X): the signal back from the spectrum of a real signal.
    std::vector<T> inverse_real(std::vector<complex_type> x) const {
        x = inverse(std::move(x));
        std::vector<T> r(n_);
        for (std::size_t i = 0; i < n_; ++i) r[i] = x[i].real();
        return r;
    }

private:
    struct Stage {
        std::size_t ip, l1, ido, tw_offset, root_offset;
    };
    struct Bluestein {
        explicit Bluestein(std::size_t m_) : m(m_), sub(m_) {}
        std::size_t m;
        FftPlan sub;                          // power-of-two plan of length m
        std::vector<complex_type> chirp;      // c_k = exp(−iπ·k²/n), k < n
        std::vector<complex_type> kernel_ft;  // forward(b)/m, b_j = conj(c_|j|) placed circularly
    };

    void check_size(std::size_t got, const char* what) const {
        if (got != n_)
            throw std::invalid_argument(std::string("prodeb: FftPlan::") + what + ": input has " + std::to_string(got) + " elements, the plan length is " +
                                        std::to_string(n_));
    }

    static detail::fft::cx<T> to_cx(std::complex<long double> z) { return {static_cast<T>(z.real()), static_cast<T>(z.imag())}; }

    void build_radix() {
        std::size_t l1 = 1;
        for (std::size_t ip : factors_) {
            const std::size_t ido = n_ / (l1 * ip);
            Stage st{ip, l1, ido, tw_.size(), roots_.size()};
            for (std::size_t j = 0; j < ip; ++j)
                for (std::size_t i = 0; i < ido; ++i)
                    tw_.push_back(to_cx(detail::fft::unit_root(std::uint64_t(j) * l1 * i, n_)));
            for (std::size_t k = 0; k < ip; ++k) roots_.push_back(to_cx(detail::fft::unit_root(k, ip)));
            stages_.push_back(st);
            l1 *= ip;
        }
    }

    void build_bluestein() {
        factors_.clear();
        const std::size_t m = detail::fft::next_pow2(2 * n_ - 1);
        auto plan = std::make_shared<Bluestein>(m);
        Bluestein& bs = *plan;
        bs.chirp.resize(n_);
        const std::uint64_t two_n = 2 * std::uint64_t(n_);
        for (std::size_t k = 0; k < n_; ++k) {
            // exp(−iπ·k²/n) = exp(−2πi·(k² mod 2n)/(2n)), reduced exactly in integers.
            const std::uint64_t kk = (std::uint64_t(k) * k) % two_n;
            bs.chirp[k] = detail::fft::to<T>(detail::fft::unit_root(kk, two_n));
        }
        std::vector<complex_type> b(m, complex_type(0));
        for (std::size_t j = 0; j < n_; ++j) {
            b[j] = std::conj(bs.chirp[j]);
            if (j > 0) b[m - j] = b[j];
        }
        std::vector<complex_type> s(bs.sub.scratch_size());
        bs.sub.forward(b.data(), s.data());
        const T inv_m = T(1) / static_cast<T>(m);
        for (auto& v : b) v *= inv_m;
        bs.kernel_ft = std::move(b);
        bluestein_ = std::move(plan);
    }

    // X_k = c_k · Σ_j (x_j c_j) conj(c_{k−j}): a circular convolution of length m.
    void bluestein_forward(complex_type* x, std::size_t stride, complex_type* scratch) const {
        const Bluestein& bs = *bluestein_;
        complex_type* a = scratch;
        complex_type* sub_scratch = scratch + bs.m;
        for (std::size_t j = 0; j < n_; ++j) a[j] = detail::fft::cmul(x[j * stride], bs.chirp[j]);
        std::fill(a + n_, a + bs.m, complex_type(0));
        bs.sub.forward(a, sub_scratch);
        // Unscaled inverse of A·B (B already carries 1/m): conj(forward(conj(A·B))).
        for (std::size_t j = 0; j < bs.m; ++j) a[j] = std::conj(detail::fft::cmul(a[j], bs.kernel_ft[j]));
        bs.sub.forward(a, sub_scratch);
        for (std::size_t k = 0; k < n_; ++k) x[k * stride] = detail::fft::cmul(bs.chirp[k], std::conj(a[k]));
    }

    std::size_t n_;
    std::vector<std::size_t> factors_;
    std::vector<Stage> stages_;
    std::vector<detail::fft::cx<T>> tw_, roots_;
    std::shared_ptr<const Bluestein> bluestein_;  // immutable, so copies of the plan may share it
};

/// A 2-D complex FFT plan for rows×cols row-major arrays (element (r, c) at x[r·cols + c]).
template <class T>
class FftPlan2D {
public:
    using value_type = T;
    using complex_type = std::complex<T>;

    /// Throws std::invalid_argument for a zero or too large dimension.
    FftPlan2D(std::size_t rows, std::size_t cols) : rows_(rows), cols_(cols), row_plan_(cols), col_plan_(rows) {}

    std::size_t rows() const noexcept { return rows_; }
    std::size_t cols() const noexcept { return cols_; }
    std::size_t size() const noexcept { return rows_ * cols_; }
    const FftPlan<T>& row_plan() const noexcept { return row_plan_; }
    const FftPlan<T>& col_plan() const noexcept { return col_plan_; }
    std::size_t scratch_size() const noexcept {
        return rows_ * cols_ + std::max(row_plan_.scratch_size(rows_), col_plan_.scratch_size(cols_));
    }

    /// In-place forward 2-D transform: along every row, then along every column.
    void forward(complex_type* x, complex_type* scratch) const {
        complex_type* t = scratch;
        complex_type* s = scratch + rows_ * cols_;
        if (rows_ == 1) {
            row_plan_.forward(x, s, 1);
        } else if (cols_ > 1) {
            // Rows as interleaved transforms of the transpose (element c of row r at t[c·rows + r]).
            transpose(x, t, rows_, cols_);
            row_plan_.forward(t, s, rows_);
            transpose(t, x, cols_, rows_);
        }
        // Columns: element r of column c is x[r·cols + c], already the interleaved layout.
        if (rows_ > 1) col_plan_.forward(x, s, cols_);
    }

    /// In-place inverse 2-D transform, scaled by 1/(rows·cols).
    void inverse(complex_type* x, complex_type* scratch) const {
        const std::size_t total = rows_ * cols_;
        for (std::size_t i = 0; i < total; ++i) x[i] = std::conj(x[i]);
        forward(x, scratch);
        const T inv = T(1) / static_cast<T>(total);
        for (std::size_t i = 0; i < total; ++i) x[i] = complex_type(x[i].real() * inv, -x[i].imag() * inv);
    }

    /// Convenience overloads (allocate their scratch). Throw std::invalid_argument on a size mismatch.
    std::vector<complex_type> forward(std::vector<complex_type> x) const {
        check_size(x.size(), "forward");
        std::vector<complex_type> s(scratch_size());
        forward(x.data(), s.data());
        return x;
    }
    std::vector<complex_type> inverse(std::vector<complex_type> x) const {
        check_size(x.size(), "inverse");
        std::vector<complex_type> s(scratch_size());
        inverse(x.data(), s.data());
        return x;
    }
    /// Real-input convenience: the full rows×cols spectrum of a real array.
    std::vector<complex_type> forward_real(const std::vector<T>& x) const {
        check_size(x.size(), "forward_real");
        return forward(std::vector<complex_type>(x.begin(), x.end()));
    }
    /// Real part of inverse(X).
    std::vector<T> inverse_real(std::vector<complex_type> x) const {
        x = inverse(std::move(x));
        std::vector<T> r(x.size());
        for (std::size_t i = 0; i < x.size(); ++i) r[i] = x[i].real();
        return r;
    }

private:
    void check_size(std::size_t got, const char* what) const {
        if (got != rows_ * cols_)
            throw std::invalid_argument(std::string("prodeb: FftPlan2D::") + what + ": input has " + std::to_string(got) + " elements, the plan is " +
                                        std::to_string(cols_) + "x" + std::to_string(rows_) + " (columns x rows)");
    }
    // dst (c×r) = transpose of src (r×c), in cache-sized blocks.
    static void transpose(const complex_type* src, complex_type* dst, std::size_t r, std::size_t c) {
        constexpr std::size_t B = 32;
        for (std::size_t i0 = 0; i0 < r; i0 += B)
            for (std::size_t j0 = 0; j0 < c; j0 += B) {
                const std::size_t i1 = std::min(r, i0 + B), j1 = std::min(c, j0 + B);
                for (std::size_t i = i0; i < i1; ++i)
                    for (std::size_t j = j0; j < j1; ++j) dst[j * r + i] = src[i * c + j];
            }
    }

    std::size_t rows_, cols_;
    FftPlan<T> row_plan_, col_plan_;
};

PRODEB_END_NAMESPACE
