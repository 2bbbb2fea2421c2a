// SPDX-License-Identifier: MIT
// prodeb — static int8 calibration: activation scales fixed ahead of time, weights packed once.
//
// Measured per call (the fallback), the int8 path reads every input map twice — once for its
// channels' ranges, once to quantise — and packs the weights for the scales it found. Calibrated,
// each int8 layer's input channel c has a fixed range [0, max[c]] and a mean (for the bias
// correction), so its s8 weights, their scales and the corrected bias are computed once (Int8Plan)
// and a call only quantises its input, band by band inside the convolution.
//
// The range's top, max[c], is the typical largest value of a calibration pass — the mean over
// passes of each pass's maximum, weighted by its pixels — with 25 % headroom, not the largest value
// ever seen: a channel's peak varies from scene to scene, and the overall maximum, set by the rarest
// scene, coarsens every other scene's steps, while the typical maximum alone saturates every scene
// brighter than the typical one. A call that clamps more than int8_clamp_tolerance of a layer's
// input values (content unlike the calibration's) measures that layer's scales itself (Conv3x3).
// Measured on the shipped model with 32 training scenes (docs/design.md §2 has the table), against
// fp32's 34.33 / 39.07 dB: the typical maximum gives 34.34 dB on the validation split but 38.82 on
// procedural depths, the overall maximum 34.17 / 38.68, the typical maximum × 1.25 34.34 / 39.00 and
// × 1.5 34.30 / 38.96.
//
//   Int8Recorder      attached to a Context (Context::int8_recorder), every int8-capable Conv3x3 in
//                     an fp32 forward adds its input's per-channel max and sum to it;
//   Int8Calibration   the result per layer, by parameter name ("m2"): what a model file stores;
//   Int8Plan          calibration + the network's weights → the packed layers, found by a layer's
//                     weight pointer (Context::int8_plan; immutable, shared by threads).
// A plan captures the weights as they were when it was made: make it again after changing them.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/kernels/conv3x3_int8.hpp"
#include "prodeb/nn/layer.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace nn {

/// One layer's calibrated input: per input channel, the top of its range (values above saturate) and its mean.
struct Int8Calibration {
    std::vector<float> max, mean;
};
/// A network's calibration, by layer name (a parameter name without ".weight").
using Int8CalibrationTable = std::map<std::string, Int8Calibration>;
/// The top of a calibrated range as a multiple of the typical maximum (above).
inline constexpr double int8_range_headroom = 1.25;
/// The share of a calibrated layer's input values that may lie above their range (clamped) before
/// the call measures its own scales: on the calibration's kind of scenes (60 validation samples of
/// the shipped model) 97 % of layer calls clamp less than this, and none more than 1 %; stiff
/// inputs clamp 0.2–27 % (a white target, maximal blur, a saturated observation: docs/design.md §2).
inline constexpr double int8_clamp_tolerance = 1e-3;

/// Collects the per-channel input statistics of the int8-capable layers during fp32 forwards (each
/// forward of a layer is one pass). Several contexts may share one recorder (observations are serialised).
class Int8Recorder {
public:
    /// Adds an input (channels ≥ 0 expected; anything else makes the layer uncalibratable).
    void observe(const float* layer_weights, kernels::Planes<const float> in) {
        std::vector<float> mx(in.channels, 0.0f);
        std::vector<double> sum(in.channels, 0.0);
        bool valid = true;
        for (std::size_t c = 0; c < in.channels; ++c)
            for (std::size_t y = 0; y < in.extent.h; ++y) {
                const float* row = in.row(c, static_cast<std::ptrdiff_t>(y));
                for (std::size_t x = 0; x < in.extent.w; ++x) {
                    valid = valid && row[x] >= 0 && std::isfinite(row[x]);
                    mx[c] = std::max(mx[c], row[x]);
                    sum[c] += double(row[x]);
                }
            }
        const std::lock_guard<std::mutex> lock(mutex_);
        Stats& s = stats_[layer_weights];
        if (s.max.empty()) {
            s.max.assign(in.channels, 0.0);
            s.sum.assign(in.channels, 0.0);
        }
        if (s.max.size() != in.channels) throw std::logic_error("prodeb: Int8Recorder: one layer seen with two channel counts");
        const double pixels = double(in.extent.h * in.extent.w);
        for (std::size_t c = 0; c < in.channels; ++c) {
            s.max[c] += double(mx[c]) * pixels;
            s.sum[c] += sum[c];
        }
        s.pixels += in.extent.h * in.extent.w;
        s.valid = s.valid && valid;
    }
    /// The calibration of every layer of `net` that was observed, by name. A layer whose input was
    /// ever negative or not finite is left out (it runs in fp32). Visiting the parameters marks the
    /// network's packs stale: call net.prepare() afterwards.
    template <class Net>
    Int8CalibrationTable table(Net& net) const {
        static_assert(std::is_same_v<typename Net::scalar, float>, "prodeb: int8 calibration is for float networks");
        const std::lock_guard<std::mutex> lock(mutex_);
        Int8CalibrationTable t;
        net.for_each_parameter([&](ParameterRef<float> p) {
            const auto it = stats_.find(p.values.data());
            const std::string suffix = ".weight";
            if (it == stats_.end() || !it->second.valid || p.name.size() <= suffix.size() ||
                p.name.compare(p.name.size() - suffix.size(), suffix.size(), suffix) != 0)
                return;
            Int8Calibration c;
            const double pixels = double(it->second.pixels);
            for (std::size_t k = 0; k < it->second.max.size(); ++k) {
                // Each pass's mean is at most its maximum, so the pixel-weighted means are ordered too
                // (the min only absorbs the rounding to float; the headroom only widens the range).
                c.max.push_back(static_cast<float>(int8_range_headroom * it->second.max[k] / pixels));
                c.mean.push_back(std::min(c.max.back(), static_cast<float>(it->second.sum[k] / pixels)));
            }
            t.emplace(p.name.substr(0, p.name.size() - suffix.size()), std::move(c));
        });
        return t;
    }
    std::size_t layers() const {
        const std::lock_guard<std::mutex> lock(mutex_);
        return stats_.size();
    }

private:
    struct Stats {
        std::vector<double> max, sum;  // Σ passes' maximum · pixels, Σ values
        std::uint64_t pixels = 0;
        bool valid = true;
    };
    mutable std::mutex mutex_;
    std::map<const float*, Stats> stats_;
};

/// A calibrated int8 layer, ready to run: inverse activation scales (In), per-output-channel weight
/// scales and corrected bias (Out), packed s8 weights (kernels::pack_conv3x3_int8).
struct Int8Layer {
    std::size_t in = 0, out = 0;
    std::vector<float> inv_scale, w_scale, bias;
    std::vector<std::int32_t> words;
};

/// The checks a layer's calibration must pass (a model file's values included): one value per input
/// channel, max finite and ≥ 0, mean finite in [0, max]. Returns what is wrong, or "" if nothing.
inline std::string int8_calibration_problem(const Int8Calibration& c, std::size_t in_channels) {
    if (c.max.size() != in_channels || c.mean.size() != in_channels)
        return "has " + std::to_string(c.max.size()) + " maxima and " + std::to_string(c.mean.size()) + " means for " +
               std::to_string(in_channels) + " input channels";
    for (std::size_t k = 0; k < in_channels; ++k) {
        if (!(std::isfinite(c.max[k]) && c.max[k] >= 0)) return "channel " + std::to_string(k) + " has an invalid maximum " + std::to_string(c.max[k]);
        if (!(std::isfinite(c.mean[k]) && c.mean[k] >= 0 && c.mean[k] <= c.max[k]))
            return "channel " + std::to_string(k) + " has a mean " + std::to_string(c.mean[k]) + " outside [0, its maximum " +
                   std::to_string(c.max[k]) + "]";
    }
    return "";
}

/// Packs one layer: weights w (OIHW, out × in × 3 × 3), bias b (out values or null).
inline Int8Layer make_int8_layer(const float* w, const float* b, std::size_t out, std::size_t in, const Int8Calibration& c) {
    const std::string problem = int8_calibration_problem(c, in);
    if (!problem.empty()) throw std::invalid_argument("prodeb: int8 calibration " + problem);
    Int8Layer l;
    l.in = in;
    l.out = out;
    std::vector<float> scale(in);
    std::vector<kernels::ValueRange> ranges(in);
    l.inv_scale.resize(in);
    for (std::size_t k = 0; k < in; ++k) {
        scale[k] = kernels::activation_scale(c.max[k]);
        l.inv_scale[k] = kernels::inverse_scale(scale[k]);
        ranges[k] = {0.0f, c.max[k], double(c.mean[k])};
    }
    l.w_scale.resize(out);
    kernels::conv3x3_int8_weight_scales(w, out, in, scale.data(), l.w_scale.data());
    l.words.resize(kernels::packed_conv3x3_int8_size(out, in));
    l.bias.resize(out);
    kernels::pack_conv3x3_int8(w, out, in, scale.data(), l.w_scale.data(), l.words.data(), ranges.data(), b, l.bias.data());
    return l;
}

/// The packed int8 layers of a network for a calibration table; a layer without calibration keeps
/// the per-call path. Immutable once made: any number of contexts may point at it.
class Int8Plan {
public:
    Int8Plan() = default;
    /// Packs every layer of `net` the table names (its weights as they are now). A name that is not
    /// a 3×3 convolution of the network, or a calibration that does not fit its layer, is an error
    /// naming it. Visiting the parameters marks the network's packs stale: call net.prepare() afterwards.
    template <class Net>
    Int8Plan(Net& net, const Int8CalibrationTable& table) : table_(table) {
        static_assert(std::is_same_v<typename Net::scalar, float>, "prodeb: int8 plans are for float networks");
        std::map<std::string, ParameterRef<float>> params;
        net.for_each_parameter([&](ParameterRef<float> p) { params.emplace(p.name, p); });
        for (const auto& [name, cal] : table) {
            const auto w = params.find(name + ".weight");
            if (w == params.end() || w->second.shape[2] != 3 || w->second.shape[3] != 3)
                throw std::invalid_argument("prodeb: int8 calibration for '" + name + "', which is not a 3×3 convolution of the network");
            const auto b = params.find(name + ".bias");
            const std::size_t out = w->second.shape[0], in = w->second.shape[1];
            const std::string problem = int8_calibration_problem(cal, in);
            if (!problem.empty()) throw std::invalid_argument("prodeb: int8 calibration of '" + name + "' " + problem);
            layers_.emplace_back(w->second.values.data(),
                                 make_int8_layer(w->second.values.data(), b == params.end() ? nullptr : b->second.values.data(), out, in, cal));
        }
    }
    /// The packed layer whose weights start at w, or null.
    const Int8Layer* find(const float* w) const {
        for (const auto& [key, layer] : layers_)
            if (key == w) return &layer;
        return nullptr;
    }
    std::size_t size() const { return layers_.size(); }
    bool empty() const { return layers_.empty(); }
    const Int8CalibrationTable& calibration() const { return table_; }

private:
    Int8CalibrationTable table_;
    std::vector<std::pair<const float*, Int8Layer>> layers_;
};

}  // namespace nn
PRODEB_END_NAMESPACE
