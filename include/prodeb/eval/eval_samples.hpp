// SPDX-License-Identifier: MIT
// prodeb — what the evaluation (evaluate.hpp) measures before it summarises: every per-scene value
// and every timed run, in scene order.
//
// The measurements of consecutive ranges of scenes, joined in order (EvalSamples::append), are
// those of the whole range, so the summary — means over scenes, medians over runs — is the same
// wherever the scenes were measured: `prodeb eval` under mpirun shares the scenes among its
// processes and process 0 joins their samples (to_bytes / from_bytes carry them between the
// processes of one job: native byte order, not a file format).
#pragma once

#include "prodeb/config.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace eval {
namespace detail {

/// One method's values over the scenes.
struct MethodSamples {
    std::vector<double> psnr, ssim, psnr_noisy, ssim_noisy;
    std::vector<std::vector<double>> ms;  // per thread count: every timed run
    double max_thread_difference = 0.0;
};

/// One point of a plot's sweep over the scenes.
struct PointSamples {
    std::vector<double> ms, psnr, ssim;
};

}  // namespace detail

struct EvalSamples {
    std::vector<detail::MethodSamples> methods;      // per method of the list
    std::vector<detail::PointSamples> zhang_nayar;  // per sweep point (with the plot's sweeps)
    std::vector<detail::PointSamples> wiener;
    std::vector<std::vector<detail::PointSamples>> refined;  // per swept network, per sweep point
    std::vector<double> calibration_ms;
    std::size_t calibration_failures = 0;
    std::vector<std::string> notes;

    /// Appends the samples of the scenes after these (same methods, options and sweeps).
    void append(const EvalSamples& later) {
        if (later.methods.size() != methods.size() || later.zhang_nayar.size() != zhang_nayar.size() || later.wiener.size() != wiener.size() ||
            later.refined.size() != refined.size())
            throw std::invalid_argument("prodeb: evaluation: samples of another method list or sweep");
        auto join = [](std::vector<double>& a, const std::vector<double>& b) { a.insert(a.end(), b.begin(), b.end()); };
        for (std::size_t m = 0; m < methods.size(); ++m) {
            detail::MethodSamples& a = methods[m];
            const detail::MethodSamples& b = later.methods[m];
            if (a.ms.size() != b.ms.size()) throw std::invalid_argument("prodeb: evaluation: samples of another thread list");
            join(a.psnr, b.psnr);
            join(a.ssim, b.ssim);
            join(a.psnr_noisy, b.psnr_noisy);
            join(a.ssim_noisy, b.ssim_noisy);
            for (std::size_t t = 0; t < a.ms.size(); ++t) join(a.ms[t], b.ms[t]);
            a.max_thread_difference = std::max(a.max_thread_difference, b.max_thread_difference);
        }
        auto join_points = [&](std::vector<detail::PointSamples>& a, const std::vector<detail::PointSamples>& b) {
            if (a.size() != b.size()) throw std::invalid_argument("prodeb: evaluation: samples of another sweep");
            for (std::size_t k = 0; k < a.size(); ++k) {
                join(a[k].ms, b[k].ms);
                join(a[k].psnr, b[k].psnr);
                join(a[k].ssim, b[k].ssim);
            }
        };
        join_points(zhang_nayar, later.zhang_nayar);
        join_points(wiener, later.wiener);
        for (std::size_t n = 0; n < refined.size(); ++n) join_points(refined[n], later.refined[n]);
        join(calibration_ms, later.calibration_ms);
        calibration_failures += later.calibration_failures;
        notes.insert(notes.end(), later.notes.begin(), later.notes.end());
    }
};

namespace detail {
/// Visits every field of `s` in one fixed order: what to_bytes writes and from_bytes reads.
template <class S, class Vec, class Size, class Text>
void visit_samples(S& s, Vec&& vec, Size&& size, Text&& text) {
    auto points = [&](auto& p) {
        std::uint64_t n = p.size();
        size(n);
        p.resize(n);
        for (auto& q : p) {
            vec(q.ms);
            vec(q.psnr);
            vec(q.ssim);
        }
    };
    std::uint64_t n = s.methods.size();
    size(n);
    s.methods.resize(n);
    for (auto& m : s.methods) {
        vec(m.psnr);
        vec(m.ssim);
        vec(m.psnr_noisy);
        vec(m.ssim_noisy);
        std::uint64_t threads = m.ms.size();
        size(threads);
        m.ms.resize(threads);
        for (auto& t : m.ms) vec(t);
        std::vector<double> d{m.max_thread_difference};
        vec(d);
        m.max_thread_difference = d.at(0);
    }
    points(s.zhang_nayar);
    points(s.wiener);
    n = s.refined.size();
    size(n);
    s.refined.resize(n);
    for (auto& r : s.refined) points(r);
    vec(s.calibration_ms);
    std::uint64_t failures = s.calibration_failures;
    size(failures);
    s.calibration_failures = static_cast<std::size_t>(failures);
    n = s.notes.size();
    size(n);
    s.notes.resize(n);
    for (auto& t : s.notes) text(t);
}
}  // namespace detail

/// The samples as bytes, for another process of the same job (native byte order).
inline std::vector<unsigned char> to_bytes(EvalSamples s) {
    std::vector<unsigned char> out;
    auto raw = [&](const void* p, std::size_t n) {
        const auto* b = static_cast<const unsigned char*>(p);
        out.insert(out.end(), b, b + n);
    };
    auto size = [&](std::uint64_t& n) { raw(&n, sizeof n); };
    detail::visit_samples(
        s,
        [&](std::vector<double>& v) {
            std::uint64_t n = v.size();
            size(n);
            raw(v.data(), v.size() * sizeof(double));
        },
        size,
        [&](std::string& t) {
            std::uint64_t n = t.size();
            size(n);
            raw(t.data(), t.size());
        });
    return out;
}

/// The samples to_bytes wrote; std::runtime_error if the bytes end early or run on.
inline EvalSamples from_bytes(std::span<const unsigned char> b) {
    std::size_t pos = 0;
    auto raw = [&](void* p, std::size_t n) {
        if (n > b.size() - pos) throw std::runtime_error("prodeb: evaluation: truncated samples from another process");
        if (n == 0) return;  // (an empty vector's data() may be null, which memcpy may not be given)
        std::memcpy(p, b.data() + pos, n);
        pos += n;
    };
    auto count = [&](std::uint64_t& n, std::size_t unit) {
        raw(&n, sizeof n);
        if (unit && n > (b.size() - pos) / unit) throw std::runtime_error("prodeb: evaluation: corrupt samples from another process");
    };
    EvalSamples s;
    detail::visit_samples(
        s,
        [&](std::vector<double>& v) {
            std::uint64_t n = 0;
            count(n, sizeof(double));
            v.resize(static_cast<std::size_t>(n));
            raw(v.data(), v.size() * sizeof(double));
        },
        [&](std::uint64_t& n) { count(n, 0); },
        [&](std::string& t) {
            std::uint64_t n = 0;
            count(n, 1);
            t.resize(static_cast<std::size_t>(n));
            raw(t.data(), t.size());
        });
    if (pos != b.size()) throw std::runtime_error("prodeb: evaluation: trailing bytes after samples from another process");
    return s;
}

}  // namespace eval
PRODEB_END_NAMESPACE
