// prodeb — ProDebNet (DESIGN §2): the dual-generator U-Net, composed from the core layers.
//
// Sub generator S (input T) and main generator M (input R) have the same 13 layers; each M
// layer's input is cat(M's own input, S's input to the same layer) (feature injection).
// The graph is not a chain, so it is written out here, but every node is a prodeb::nn layer
// and every concatenation is free: feature maps are written straight into channel slices of
// a few "group" tensors laid out so that each cat(...) of §2 is a contiguous channel range:
//
//   gin [R, T]              H     m1 input (s1 reads T)
//   g1  [m1, s1]            H     m2 input
//   g2  [m10, m2, s10, s2]  H     m11 input; s11 reads [s10, s2]
//   g3p [pool m2, pool s2]  H/2   m3 input;  s3 reads pool s2
//   g3  [m3, s3]            H/2   m4 input
//   g4  [m7, m4, s7, s4]    H/2   m8 input;  s8 reads [s7, s4]
//   g5p [pool m4, pool s4]  H/4   m5 input;  s5 reads pool s4
//   g5  [m5, s5]            H/4   m6 input
//   g6  [m6, s6]            H/4   m7 input;  s7 reads s6
//   g8  [m8, s8]            H/2   m9 input
//   g9  [m9, s9]            H/2   m10 input; s10 reads s9
//   g11 [m11, s11]          H     m12 input
//   g12 [m12, s12]          H     P̂ input;  T̂ reads s12
//
// ProDebNetTraining<C> adds the T̂ head, keeps the groups for backward and owns gradient
// buffers; ProDebNet<C> (deployment) has neither the T̂ head nor any backward machinery.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn.hpp"
#include "prodeb/tensor.hpp"

#include <string>
#include <type_traits>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

using nn::act::ReLU;
using nn::act::Sigmoid;
using nn::Conv3x3;
using nn::UpConv2;

struct NoHead {};

/// Parameters and layers of ProDebNet at width C. `WithTargetHead` adds T̂ = sigmoid(conv3(s12)).
template <std::size_t C, class T, bool WithTargetHead>
struct Layers {
    static_assert(C >= 1 && C <= 256, "prodeb: ProDebNet width must be in [1, 256]");
    // Sub generator S.
    Conv3x3<1, C, ReLU, T> s1;
    Conv3x3<C, C, ReLU, T> s2;
    Conv3x3<C, 2 * C, ReLU, T> s3;
    Conv3x3<2 * C, 2 * C, ReLU, T> s4;
    Conv3x3<2 * C, 4 * C, ReLU, T> s5;
    Conv3x3<4 * C, 4 * C, ReLU, T> s6;
    UpConv2<4 * C, 2 * C, ReLU, T> s7;
    Conv3x3<4 * C, 2 * C, ReLU, T> s8;
    Conv3x3<2 * C, 2 * C, ReLU, T> s9;
    UpConv2<2 * C, C, ReLU, T> s10;
    Conv3x3<2 * C, C, ReLU, T> s11;
    Conv3x3<C, C, ReLU, T> s12;
    [[no_unique_address]] std::conditional_t<WithTargetHead, Conv3x3<C, 1, Sigmoid, T>, NoHead> t_head;
    // Main generator M (feature injection doubles every input).
    Conv3x3<2, C, ReLU, T> m1;
    Conv3x3<2 * C, C, ReLU, T> m2;
    Conv3x3<2 * C, 2 * C, ReLU, T> m3;
    Conv3x3<4 * C, 2 * C, ReLU, T> m4;
    Conv3x3<4 * C, 4 * C, ReLU, T> m5;
    Conv3x3<8 * C, 4 * C, ReLU, T> m6;
    UpConv2<8 * C, 2 * C, ReLU, T> m7;
    Conv3x3<8 * C, 2 * C, ReLU, T> m8;
    Conv3x3<4 * C, 2 * C, ReLU, T> m9;
    UpConv2<4 * C, C, ReLU, T> m10;
    Conv3x3<4 * C, C, ReLU, T> m11;
    Conv3x3<2 * C, C, ReLU, T> m12;
    Conv3x3<2 * C, 1, Sigmoid, T> p_head;
    nn::MaxPool2Of<C, T> pool_m2, pool_s2;
    nn::MaxPool2Of<2 * C, T> pool_m4, pool_s4;

    /// Visits every parameter tensor with a stable name ("s1.weight", ..., "p_head.bias").
    /// The T̂ head comes last so a deployment model is a prefix-compatible subset.
    template <class F>
    void for_each_parameter(F&& f) {
        auto visit = [&](const char* name, auto& layer) {
            layer.for_each_parameter([&](nn::ParameterRef<T> p) {
                p.name = std::string(name) + "." + p.name;
                f(p);
            });
        };
        visit("s1", s1); visit("s2", s2); visit("s3", s3); visit("s4", s4); visit("s5", s5); visit("s6", s6);
        visit("s7", s7); visit("s8", s8); visit("s9", s9); visit("s10", s10); visit("s11", s11); visit("s12", s12);
        visit("m1", m1); visit("m2", m2); visit("m3", m3); visit("m4", m4); visit("m5", m5); visit("m6", m6);
        visit("m7", m7); visit("m8", m8); visit("m9", m9); visit("m10", m10); visit("m11", m11); visit("m12", m12);
        visit("p_head", p_head);
        if constexpr (WithTargetHead) visit("t_head", t_head);
    }
};

/// Activation groups of one forward pass (see the header comment).
template <std::size_t C, class T>
struct Groups {
    Tensor<2, T> gin;
    Tensor<2 * C, T> g1;
    Tensor<4 * C, T> g2;
    Tensor<2 * C, T> g3p;
    Tensor<4 * C, T> g3;
    Tensor<8 * C, T> g4;
    Tensor<4 * C, T> g5p;
    Tensor<8 * C, T> g5;
    Tensor<8 * C, T> g6;
    Tensor<4 * C, T> g8;
    Tensor<4 * C, T> g9;
    Tensor<2 * C, T> g11;
    Tensor<2 * C, T> g12;
    Extent extent{};

    void resize(Extent e) {
        if (extent == e) return;
        const Extent h2{e.h / 2, e.w / 2}, h4{e.h / 4, e.w / 4};
        gin.resize(e); g1.resize(e); g2.resize(e); g11.resize(e); g12.resize(e);
        g3p.resize(h2); g3.resize(h2); g4.resize(h2); g8.resize(h2); g9.resize(h2);
        g5p.resize(h4); g5.resize(h4); g6.resize(h4);
        extent = e;
    }
    /// Sets every interior value to 0 (gradient accumulators).
    void clear() {
        gin.fill(0); g1.fill(0); g2.fill(0); g3p.fill(0); g3.fill(0); g4.fill(0); g5p.fill(0);
        g5.fill(0); g6.fill(0); g8.fill(0); g9.fill(0); g11.fill(0); g12.fill(0);
    }
};

template <std::size_t B, std::size_t N, std::size_t C, class T>
auto ch(Tensor<C, T>& t) { return t.view().template channels_view<B, N>(); }
template <std::size_t B, std::size_t N, std::size_t C, class T>
auto cch(const Tensor<C, T>& t) { return ConstView<N, T>(t.view().template channels_view<B, N>()); }

template <std::size_t C, class T, bool Training>
class Graph {
public:
    static constexpr std::size_t width = C;
    static constexpr std::size_t input_multiple = 4;
    using scalar = T;
    using layers_type = Layers<C, T, Training>;

    layers_type& layers() { return layers_; }
    const layers_type& layers() const { return layers_; }
    template <class F>
    void for_each_parameter(F&& f) { layers_.for_each_parameter(std::forward<F>(f)); }
    void zero_grad() { for_each_parameter([](nn::ParameterRef<T> p) { for (auto& g : p.grads) g = T(0); }); }

    /// P̂ (and, in training, T̂) for target T and observation R; extents must be multiples of 4.
    void forward(ConstView<1, T> target, ConstView<1, T> observed, TensorView<1, T> p_hat, TensorView<1, T> t_hat = {}) {
        const Extent e = target.extent();
        if (e.h % 4 != 0 || e.w % 4 != 0 || e.h == 0 || e.w == 0)
            throw std::invalid_argument("prodeb: ProDebNet needs height and width that are multiples of 4, got " + to_string(e) +
                                        " (prodeb::prodebnet::compensate pads any size >= 4x4)");
        nn::require_extent(observed, e, "ProDebNet observation R");
        nn::require_extent(p_hat, e, "ProDebNet output P");
        g_.resize(e);
        auto& L = layers_;
        ::prodeb::copy<1, T>(observed, ch<0, 1>(g_.gin));
        ::prodeb::copy<1, T>(target, ch<1, 1>(g_.gin));
        constexpr std::size_t C2 = 2 * C, C3 = 3 * C, C4 = 4 * C, C6 = 6 * C;
        L.s1.forward(cch<1, 1>(g_.gin), ch<C, C>(g_.g1));
        L.m1.forward(g_.gin.cview(), ch<0, C>(g_.g1));
        L.s2.forward(cch<C, C>(g_.g1), ch<C3, C>(g_.g2));
        L.m2.forward(g_.g1.cview(), ch<C, C>(g_.g2));
        L.pool_m2.forward(cch<C, C>(g_.g2), ch<0, C>(g_.g3p));
        L.pool_s2.forward(cch<C3, C>(g_.g2), ch<C, C>(g_.g3p));
        L.s3.forward(cch<C, C>(g_.g3p), ch<C2, C2>(g_.g3));
        L.m3.forward(g_.g3p.cview(), ch<0, C2>(g_.g3));
        L.s4.forward(cch<C2, C2>(g_.g3), ch<C6, C2>(g_.g4));
        L.m4.forward(g_.g3.cview(), ch<C2, C2>(g_.g4));
        L.pool_m4.forward(cch<C2, C2>(g_.g4), ch<0, C2>(g_.g5p));
        L.pool_s4.forward(cch<C6, C2>(g_.g4), ch<C2, C2>(g_.g5p));
        L.s5.forward(cch<C2, C2>(g_.g5p), ch<C4, C4>(g_.g5));
        L.m5.forward(g_.g5p.cview(), ch<0, C4>(g_.g5));
        L.s6.forward(cch<C4, C4>(g_.g5), ch<C4, C4>(g_.g6));
        L.m6.forward(g_.g5.cview(), ch<0, C4>(g_.g6));
        L.s7.forward(cch<C4, C4>(g_.g6), ch<C4, C2>(g_.g4));
        L.m7.forward(g_.g6.cview(), ch<0, C2>(g_.g4));
        L.s8.forward(cch<C4, C4>(g_.g4), ch<C2, C2>(g_.g8));
        L.m8.forward(g_.g4.cview(), ch<0, C2>(g_.g8));
        L.s9.forward(cch<C2, C2>(g_.g8), ch<C2, C2>(g_.g9));
        L.m9.forward(g_.g8.cview(), ch<0, C2>(g_.g9));
        L.s10.forward(cch<C2, C2>(g_.g9), ch<C2, C>(g_.g2));
        L.m10.forward(g_.g9.cview(), ch<0, C>(g_.g2));
        L.s11.forward(cch<C2, C2>(g_.g2), ch<C, C>(g_.g11));
        L.m11.forward(g_.g2.cview(), ch<0, C>(g_.g11));
        L.s12.forward(cch<C, C>(g_.g11), ch<C, C>(g_.g12));
        L.m12.forward(g_.g11.cview(), ch<0, C>(g_.g12));
        if constexpr (Training) {
            if (!t_hat.empty()) {
                nn::require_extent(t_hat, e, "ProDebNet output T-hat");
                L.t_head.forward(cch<C, C>(g_.g12), t_hat);
            }
        }
        L.p_head.forward(g_.g12.cview(), p_hat);
    }

    /// Accumulates parameter gradients for upstream gradients dP (and dT̂, may be empty) of the
    /// last forward; p_hat / t_hat are that forward's outputs.
    void backward(ConstView<1, T> p_hat, ConstView<1, T> d_p, ConstView<1, T> t_hat = {}, ConstView<1, T> d_t = {})
        requires Training
    {
        auto& L = layers_;
        d_.resize(g_.extent);
        d_.clear();
        constexpr std::size_t C2 = 2 * C, C3 = 3 * C, C4 = 4 * C, C6 = 6 * C;
        back(L.p_head, g_.g12.cview(), p_hat, d_p, d_.g12.view());
        if (!d_t.empty()) back(L.t_head, cch<C, C>(g_.g12), t_hat, d_t, ch<C, C>(d_.g12));
        back(L.m12, g_.g11.cview(), cch<0, C>(g_.g12), cch<0, C>(d_.g12), d_.g11.view());
        back(L.s12, cch<C, C>(g_.g11), cch<C, C>(g_.g12), cch<C, C>(d_.g12), ch<C, C>(d_.g11));
        back(L.m11, g_.g2.cview(), cch<0, C>(g_.g11), cch<0, C>(d_.g11), d_.g2.view());
        back(L.s11, cch<C2, C2>(g_.g2), cch<C, C>(g_.g11), cch<C, C>(d_.g11), ch<C2, C2>(d_.g2));
        back(L.m10, g_.g9.cview(), cch<0, C>(g_.g2), cch<0, C>(d_.g2), d_.g9.view());
        back(L.s10, cch<C2, C2>(g_.g9), cch<C2, C>(g_.g2), cch<C2, C>(d_.g2), ch<C2, C2>(d_.g9));
        back(L.m9, g_.g8.cview(), cch<0, C2>(g_.g9), cch<0, C2>(d_.g9), d_.g8.view());
        back(L.s9, cch<C2, C2>(g_.g8), cch<C2, C2>(g_.g9), cch<C2, C2>(d_.g9), ch<C2, C2>(d_.g8));
        back(L.m8, g_.g4.cview(), cch<0, C2>(g_.g8), cch<0, C2>(d_.g8), d_.g4.view());
        back(L.s8, cch<C4, C4>(g_.g4), cch<C2, C2>(g_.g8), cch<C2, C2>(d_.g8), ch<C4, C4>(d_.g4));
        back(L.m7, g_.g6.cview(), cch<0, C2>(g_.g4), cch<0, C2>(d_.g4), d_.g6.view());
        back(L.s7, cch<C4, C4>(g_.g6), cch<C4, C2>(g_.g4), cch<C4, C2>(d_.g4), ch<C4, C4>(d_.g6));
        back(L.m6, g_.g5.cview(), cch<0, C4>(g_.g6), cch<0, C4>(d_.g6), d_.g5.view());
        back(L.s6, cch<C4, C4>(g_.g5), cch<C4, C4>(g_.g6), cch<C4, C4>(d_.g6), ch<C4, C4>(d_.g5));
        back(L.m5, g_.g5p.cview(), cch<0, C4>(g_.g5), cch<0, C4>(d_.g5), d_.g5p.view());
        back(L.s5, cch<C2, C2>(g_.g5p), cch<C4, C4>(g_.g5), cch<C4, C4>(d_.g5), ch<C2, C2>(d_.g5p));
        back(L.pool_m4, cch<C2, C2>(g_.g4), ConstView<C2, T>{}, cch<0, C2>(d_.g5p), ch<C2, C2>(d_.g4));
        back(L.pool_s4, cch<C6, C2>(g_.g4), ConstView<C2, T>{}, cch<C2, C2>(d_.g5p), ch<C6, C2>(d_.g4));
        back(L.m4, g_.g3.cview(), cch<C2, C2>(g_.g4), cch<C2, C2>(d_.g4), d_.g3.view());
        back(L.s4, cch<C2, C2>(g_.g3), cch<C6, C2>(g_.g4), cch<C6, C2>(d_.g4), ch<C2, C2>(d_.g3));
        back(L.m3, g_.g3p.cview(), cch<0, C2>(g_.g3), cch<0, C2>(d_.g3), d_.g3p.view());
        back(L.s3, cch<C, C>(g_.g3p), cch<C2, C2>(g_.g3), cch<C2, C2>(d_.g3), ch<C, C>(d_.g3p));
        back(L.pool_m2, cch<C, C>(g_.g2), ConstView<C, T>{}, cch<0, C>(d_.g3p), ch<C, C>(d_.g2));
        back(L.pool_s2, cch<C3, C>(g_.g2), ConstView<C, T>{}, cch<C, C>(d_.g3p), ch<C3, C>(d_.g2));
        back(L.m2, g_.g1.cview(), cch<C, C>(g_.g2), cch<C, C>(d_.g2), d_.g1.view());
        back(L.s2, cch<C, C>(g_.g1), cch<C3, C>(g_.g2), cch<C3, C>(d_.g2), ch<C, C>(d_.g1));
        back(L.m1, g_.gin.cview(), cch<0, C>(g_.g1), cch<0, C>(d_.g1), TensorView<2, T>{});
        back(L.s1, cch<1, 1>(g_.gin), cch<C, C>(g_.g1), cch<C, C>(d_.g1), TensorView<1, T>{});
    }

private:
    /// Runs layer.backward and adds its input gradient into `acc` (empty: not wanted).
    template <class L>
    void back(L& layer, ConstView<L::in_channels, T> x, ConstView<L::out_channels, T> y, ConstView<L::out_channels, T> dy,
              TensorView<L::in_channels, T> acc) {
        nn::NoCache cache;
        if (acc.empty()) {
            layer.backward(x, y, dy, acc, cache);
            return;
        }
        auto tmp = tmp_.template view<L::in_channels>(x.extent());
        layer.backward(x, y, dy, tmp, cache);
        add_parallel<L::in_channels>(ConstView<L::in_channels, T>(tmp), acc);
    }
    template <std::size_t N>
    static void add_parallel(ConstView<N, T> src, TensorView<N, T> dst) {
        const std::size_t H = src.height(), W = src.width();
        parallel_for(N * H, [&](std::size_t b, std::size_t e) {
            for (std::size_t t = b; t < e; ++t) {
                const T* s = src.row(t / H, static_cast<std::ptrdiff_t>(t % H));
                T* d = dst.row(t / H, static_cast<std::ptrdiff_t>(t % H));
                for (std::size_t i = 0; i < W; ++i) d[i] += s[i];
            }
        });
    }

    layers_type layers_;
    Groups<C, T> g_;
    [[no_unique_address]] std::conditional_t<Training, Groups<C, T>, NoHead> d_;
    nn::Workspace<T> tmp_;
};

/// Deployment network: P = ProDebNet(T, R); no T̂ head, no backward.
template <std::size_t C, class T = float>
using ProDebNet = Graph<C, T, false>;
/// Training network: also T̂, and backward.
template <std::size_t C, class T = float>
using ProDebNetTraining = Graph<C, T, true>;

}  // namespace prodebnet
PRODEB_END_NAMESPACE
