// SPDX-License-Identifier: MIT
// prodeb — prodebnet::Model: a loaded ProDebNet of any supported width behind one type.
//
// An application that only has a model file does not know the width C at compile time;
// Model::load reads it from the file and instantiates the matching ProDebNet<C> (the widths
// in `supported_widths`). The loaded model is immutable (weights packed once, at load) and
// shared: copies of a Model share one network, and compensate() may be called from any
// number of threads at once, each with its own Model::Context (the feature maps of a call;
// reused across calls, so a thread that keeps its context allocates nothing after the first
// call at a given size).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/prodebnet/compensate.hpp"
#include "prodeb/prodebnet/model_file.hpp"
#include "prodeb/prodebnet/network.hpp"

#include <array>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

// The widths a Model can hold (docs/design.md §2: 8, 16, 32, 64). An embedded build that runs one
// model can compile only its width, -DPRODEB_MODEL_WIDTH=16 (a quarter of the network code; a model
// of another width is refused on load). Such a build has its own ABI namespace (config.hpp).
#if defined(PRODEB_MODEL_WIDTH)
static_assert(PRODEB_MODEL_WIDTH == 8 || PRODEB_MODEL_WIDTH == 16 || PRODEB_MODEL_WIDTH == 32 || PRODEB_MODEL_WIDTH == 64,
              "prodeb: PRODEB_MODEL_WIDTH must be 8, 16, 32 or 64");
#define PRODEB_DETAIL_EACH_MODEL_WIDTH(X, ARG) X(ARG, PRODEB_MODEL_WIDTH)
#else
#define PRODEB_DETAIL_EACH_MODEL_WIDTH(X, ARG) X(ARG, 8) X(ARG, 16) X(ARG, 32) X(ARG, 64)
#endif
#define PRODEB_DETAIL_LIST_ITEM(ARG, C) C,
inline constexpr auto supported_widths = std::to_array<std::size_t>({PRODEB_DETAIL_EACH_MODEL_WIDTH(PRODEB_DETAIL_LIST_ITEM, )});
#undef PRODEB_DETAIL_LIST_ITEM

/// The supported widths as text, "8, 16, 32, 64".
inline std::string supported_widths_text() {
    std::string s;
    for (std::size_t c : supported_widths) {
        if (!s.empty()) s += ", ";
        s += std::to_string(c);
    }
    return s;
}

/// Calls f(std::integral_constant<std::size_t, C>{}) for the runtime width c, if supported.
template <class F>
decltype(auto) with_width(std::size_t c, F&& f) {
    const auto unsupported = [c] {
        return std::invalid_argument("prodeb: ProDebNet width " + std::to_string(c) + " is not supported by this build (" + supported_widths_text() + ")");
    };
    return [&]<std::size_t... I>(std::index_sequence<I...>) -> decltype(auto) {
        using R = decltype(f(std::integral_constant<std::size_t, supported_widths[0]>{}));
        if constexpr (std::is_void_v<R>) {
            bool done = ((c == supported_widths[I] ? (f(std::integral_constant<std::size_t, supported_widths[I]>{}), true) : false) || ...);
            if (!done) throw unsupported();
        } else {
            std::optional<R> r;
            (void)((c == supported_widths[I] ? (r.emplace(f(std::integral_constant<std::size_t, supported_widths[I]>{})), true) : false) || ...);
            if (!r) throw unsupported();
            return R(std::move(*r));
        }
    }(std::make_index_sequence<supported_widths.size()>{});
}

class Model {
public:
    /// Per-thread memory of compensate() calls.
    using Context = nn::Context<float>;

    /// Loads and checks a model (see model_file.hpp; the test vector runs on load).
    static Model load(std::span<const unsigned char> bytes, const std::string& source = "(memory)", const ModelLimits& limits = {}) {
        const ModelFileContents contents = parse_model(bytes, source, limits);
        return with_width(contents.width, [&](auto c) { return Model(make_impl<decltype(c)::value>(contents)); });
    }
    static Model load_file(const std::string& path, const ModelLimits& limits = {}) { return load(read_model_file(path, limits), path, limits); }
    /// Wraps an existing deployment network (its parameters are copied), with an int8 calibration
    /// for it if one is given (nn::Int8Recorder::table).
    template <std::size_t C>
    static Model from_network(ProDebNet<C>& net, const nn::Int8CalibrationTable& calibration = {}) {
        return Model(make_impl<C>(net, calibration));
    }

    std::size_t width() const { return impl_->width(); }
    /// The int8 calibration the model holds (empty: int8 layers measure their input per call).
    const nn::Int8CalibrationTable& int8_calibration() const { return impl_->int8_plan().calibration(); }
    /// P for target T and observation R = F(T) + n (any size >= 4x4). Thread-safe for distinct contexts.
    Image compensate(const Image& target, const Image& observed, Context& ctx) const { return impl_->compensate(target, observed, ctx); }
    /// The same in a given precision (nn/precision.hpp): int8 runs the convolutions that qualify in
    /// int8 on a CPU that has it (an error on one that has not: nn::resolve picks what the CPU has).
    Image compensate(const Image& target, const Image& observed, Context& ctx, nn::Precision precision) const {
        if (!nn::precision_supported(precision))
            throw std::runtime_error(std::string("prodeb: ") + nn::to_string(precision) + " precision is not supported on this CPU");
        struct Restore {
            Context& ctx;
            nn::Precision before;
            ~Restore() { ctx.precision = before; }
        } restore{ctx, ctx.precision};
        ctx.precision = precision;
        return impl_->compensate(target, observed, ctx);
    }
    /// One-shot form with a fresh context.
    Image compensate(const Image& target, const Image& observed) const {
        Context ctx;
        return compensate(target, observed, ctx);
    }

private:
    struct Base {
        virtual ~Base() = default;
        virtual std::size_t width() const = 0;
        virtual Image compensate(const Image&, const Image&, Context&) const = 0;
        virtual const nn::Int8Plan& int8_plan() const = 0;
    };
    template <std::size_t C>
    struct Impl final : Base {
        ProDebNet<C> net;
        nn::Int8Plan plan;  // of net's weights
        /// Packs the calibrated layers of net (nothing without a calibration). Making the plan visits
        /// the parameters, which marks net's packs stale: they are packed again here, and only then.
        void attach_int8_plan(const nn::Int8CalibrationTable& calibration) {
            if (calibration.empty()) return;
            plan = nn::Int8Plan(net, calibration);
            net.prepare();
        }
        std::size_t width() const override { return C; }
        const nn::Int8Plan& int8_plan() const override { return plan; }
        Image compensate(const Image& t, const Image& r, Context& ctx) const override {
            struct Restore {
                Context& ctx;
                const nn::Int8Plan* before;
                ~Restore() { ctx.int8_plan = before; }
            } restore{ctx, ctx.int8_plan};
            ctx.int8_plan = &plan;
            return prodebnet::compensate(net, t, r, ctx);
        }
    };
    // The network code of width C (nearly all of a program's prodeb code) is reached only through
    // these two, which are not inline: a program can compile them once per width in a file of its
    // own and declare them extern everywhere else (PRODEB_MODEL_INSTANCES below).
    template <std::size_t C>
    static std::shared_ptr<const Base> make_impl(const ModelFileContents& contents);
    template <std::size_t C>
    static std::shared_ptr<const Base> make_impl(ProDebNet<C>& net, const nn::Int8CalibrationTable& calibration);

    explicit Model(std::shared_ptr<const Base> impl) : impl_(std::move(impl)) {}
    std::shared_ptr<const Base> impl_;
};

template <std::size_t C>
std::shared_ptr<const Model::Base> Model::make_impl(const ModelFileContents& contents) {
    auto impl = std::make_shared<Impl<C>>();
    const nn::Int8CalibrationTable calibration = stored_calibration(contents);
    fill_model(impl->net, contents);
    try {
        impl->attach_int8_plan(calibration);
    } catch (const std::invalid_argument& e) {
        const std::string what = e.what(), prefix = "prodeb: ";
        contents.fail(what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
    }
    return impl;
}

template <std::size_t C>
std::shared_ptr<const Model::Base> Model::make_impl(ProDebNet<C>& net, const nn::Int8CalibrationTable& calibration) {
    auto impl = std::make_shared<Impl<C>>();
    copy_parameters_by_name(impl->net, net);
    impl->attach_int8_plan(calibration);
    return impl;
}

}  // namespace prodebnet
PRODEB_END_NAMESPACE

// Compiling the network code once (docs/embedded.md, "Compile time"). Every translation unit that
// loads a Model instantiates the network of each supported width and the kernels, about 24 s of gcc
// -O2 for all four. A program with several such files, or one that wants its own files to compile
// in seconds, puts
//     PRODEB_MODEL_INSTANCES()
// in one file of its own and defines PRODEB_MODEL_INSTANCES_ELSEWHERE in all of them (with -D, or
// before the include): the widths and the kernels are then declared extern, and only that file
// compiles them. A width left out is a link error naming Model::make_impl<C>.
#define PRODEB_DETAIL_MODEL_INSTANCE(KEYWORD, C)                                                                                     \
    KEYWORD template std::shared_ptr<const ::prodeb::prodebnet::Model::Base> prodeb::prodebnet::Model::make_impl<C>(              \
        const ::prodeb::prodebnet::ModelFileContents&);                                                                              \
    KEYWORD template std::shared_ptr<const ::prodeb::prodebnet::Model::Base> prodeb::prodebnet::Model::make_impl<C>(              \
        ::prodeb::prodebnet::ProDebNet<C>&, const ::prodeb::nn::Int8CalibrationTable&);
/// Every width of `supported_widths` (all four, or PRODEB_MODEL_WIDTH's), and the kernels they share
/// (nn/kernels/instances.hpp), in one file.
#define PRODEB_MODEL_INSTANCES() PRODEB_DETAIL_EACH_MODEL_WIDTH(PRODEB_DETAIL_MODEL_INSTANCE, ) PRODEB_DETAIL_KERNEL_INSTANCES()
#if defined(PRODEB_MODEL_INSTANCES_ELSEWHERE)
PRODEB_DETAIL_EACH_MODEL_WIDTH(PRODEB_DETAIL_MODEL_INSTANCE, extern)
#endif
