// SPDX-License-Identifier: MIT
// prodeb — the Adam optimiser (docs/design.md §6: lr 1e-3, β = (0.9, 0.999)), with optional
// gradient-norm clipping and a learning-rate schedule. Deterministic: the update of every
// parameter depends only on its own history.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/layer.hpp"

#include <cmath>
#include <cstdint>
#include <functional>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace nn {

struct AdamOptions {
    double lr = 1e-3;
    double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
    double clip_grad_norm = 0;  // 0 = no clipping; otherwise the global L2 norm is capped
    /// Learning-rate multiplier as a function of the step (1-based); empty = constant.
    std::function<double(std::uint64_t)> schedule;
};

/// Cosine decay from 1 to `floor` over `total` steps after a linear warm-up of `warmup` steps.
inline std::function<double(std::uint64_t)> cosine_schedule(std::uint64_t total, std::uint64_t warmup = 0, double floor = 0.05) {
    return [=](std::uint64_t step) {
        if (warmup > 0 && step <= warmup) return double(step) / double(warmup);
        if (step >= total) return floor;
        const double t = double(step - warmup) / double(total > warmup ? total - warmup : 1);
        return floor + (1.0 - floor) * 0.5 * (1.0 + std::cos(3.141592653589793 * t));
    };
}

class Adam {
public:
    explicit Adam(AdamOptions o = {}) : opt_(std::move(o)) {
        if (!(opt_.lr > 0) || !(opt_.beta1 >= 0 && opt_.beta1 < 1) || !(opt_.beta2 >= 0 && opt_.beta2 < 1) || !(opt_.eps > 0) ||
            !(opt_.clip_grad_norm >= 0))
            throw std::invalid_argument("prodeb: invalid Adam options");
    }

    /// One update from the accumulated gradients (multiplied by grad_scale first, e.g.
    /// 1/batch). Returns the global gradient norm before clipping.
    template <class Net>
    double step(Net& net, double grad_scale = 1.0) {
        using T = typename Net::scalar;
        double norm2 = 0;
        net.for_each_parameter([&](ParameterRef<T> p) {
            for (auto g : p.grads) norm2 += (double(g) * grad_scale) * (double(g) * grad_scale);
        });
        const double norm = std::sqrt(norm2);
        if (!std::isfinite(norm)) throw std::domain_error("prodeb: non-finite gradient (norm " + std::to_string(norm) + ")");
        double scale = grad_scale;
        if (opt_.clip_grad_norm > 0 && norm > opt_.clip_grad_norm) scale *= opt_.clip_grad_norm / norm;
        ++t_;
        const double lr = opt_.lr * (opt_.schedule ? opt_.schedule(t_) : 1.0);
        const double bc1 = 1 - std::pow(opt_.beta1, double(t_)), bc2 = 1 - std::pow(opt_.beta2, double(t_));
        std::size_t k = 0;
        net.for_each_parameter([&](ParameterRef<T> p) {
            if (k == m_.size()) {
                m_.emplace_back(p.values.size(), 0.0);
                v_.emplace_back(p.values.size(), 0.0);
            }
            auto& m = m_[k];
            auto& v = v_[k];
            if (m.size() != p.values.size()) throw std::logic_error("prodeb: Adam used with a different network");
            for (std::size_t i = 0; i < p.values.size(); ++i) {
                const double g = double(p.grads[i]) * scale;
                m[i] = opt_.beta1 * m[i] + (1 - opt_.beta1) * g;
                v[i] = opt_.beta2 * v[i] + (1 - opt_.beta2) * g * g;
                const double update = lr * (m[i] / bc1) / (std::sqrt(v[i] / bc2) + opt_.eps);
                p.values[i] = static_cast<T>(double(p.values[i]) - update);
            }
            ++k;
        });
        net.prepare();
        return norm;
    }
    std::uint64_t steps() const { return t_; }
    const AdamOptions& options() const { return opt_; }

    /// State for checkpoints (step count and moments) as native doubles (prodeb assumes a
    /// little-endian machine: see serialize.hpp).
    void save(std::ostream& os) const {
        const std::uint64_t n = m_.size();
        os.write(reinterpret_cast<const char*>(&t_), 8);
        os.write(reinterpret_cast<const char*>(&n), 8);
        for (std::size_t k = 0; k < n; ++k) {
            const std::uint64_t c = m_[k].size();
            os.write(reinterpret_cast<const char*>(&c), 8);
            os.write(reinterpret_cast<const char*>(m_[k].data()), static_cast<std::streamsize>(c * 8));
            os.write(reinterpret_cast<const char*>(v_[k].data()), static_cast<std::streamsize>(c * 8));
        }
    }
    void load(std::istream& is) {
        std::uint64_t t = 0, n = 0;
        if (!is.read(reinterpret_cast<char*>(&t), 8) || !is.read(reinterpret_cast<char*>(&n), 8) || n > (1u << 20))
            throw std::runtime_error("prodeb: corrupt optimiser state");
        std::vector<std::vector<double>> m(n), v(n);
        for (std::size_t k = 0; k < n; ++k) {
            std::uint64_t c = 0;
            if (!is.read(reinterpret_cast<char*>(&c), 8) || c > (std::uint64_t(1) << 32)) throw std::runtime_error("prodeb: corrupt optimiser state");
            m[k].resize(c);
            v[k].resize(c);
            if (!is.read(reinterpret_cast<char*>(m[k].data()), static_cast<std::streamsize>(c * 8)) ||
                !is.read(reinterpret_cast<char*>(v[k].data()), static_cast<std::streamsize>(c * 8)))
                throw std::runtime_error("prodeb: truncated optimiser state");
        }
        t_ = t;
        m_ = std::move(m);
        v_ = std::move(v);
    }

private:
    AdamOptions opt_;
    std::uint64_t t_ = 0;
    std::vector<std::vector<double>> m_, v_;
};

}  // namespace nn
PRODEB_END_NAMESPACE
