// prodeb — ProDebNet inference for any image size (DESIGN §2, §7 `prodeb compensate`).
//
// P = ProDebNet(T, R) where T is the target and R = F(T) + n the observed projection of the
// unscaled target. Inputs of any size >= 4x4 are reflect-padded to multiples of 4 and the
// output is cropped back.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/nn/run_padded.hpp"
#include "prodeb/prodebnet/network.hpp"

#include <stdexcept>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

template <class Net>
Image compensate(Net& net, const Image& target, const Image& observed) {
    require_same_size(target, observed, "compensate (target vs observed)");
    const Extent e = target.extent();
    if (e.h < 4 || e.w < 4) throw std::invalid_argument("prodeb: compensate needs images of at least 4x4, got " + to_string(e));
    check_finite(target, "target image");
    check_finite(observed, "observed image");
    const Extent padded{nn::round_up_to(e.h, 4), nn::round_up_to(e.w, 4)};
    Tensor<1> t = to_tensor(target), r = to_tensor(observed);
    Tensor<1> tp(padded), rp(padded), p(padded);
    nn::reflect_pad<1, float>(t.cview(), tp.view());
    nn::reflect_pad<1, float>(r.cview(), rp.view());
    net.forward(tp.cview(), rp.cview(), p.view());
    Image out(e);
    for (std::size_t y = 0; y < e.h; ++y)
        for (std::size_t x = 0; x < e.w; ++x) out(y, x) = p(0, y, x);
    return out;
}

}  // namespace prodebnet
PRODEB_END_NAMESPACE
