// SPDX-License-Identifier: MIT
// The usage example of README.md, kept compiling.
#include <prodeb/prodeb.hpp>

#include <cstdio>

using namespace prodeb::nn;

// A small U-Net as a type: cat(up(...), skip) is Concat<down-branch, Identity>.
using Net = Sequential<Conv3x3<1, 8, act::ReLU>, Conv3x3<8, 8, act::ReLU>,
                       Concat<Sequential<MaxPool2, Conv3x3<8, 16, act::ReLU>, UpConv2<16, 8, act::ReLU>>, Identity>,
                       Conv3x3<16, 1, act::Sigmoid>>;
static_assert(Net::out_extent({256, 256}) == prodeb::Extent{256, 256});

int main() {
    Net net;
    he_initialise(net, /*seed=*/1);
    Context<float> ctx;                        // per-thread feature maps, reused across calls
    prodeb::Tensor<1> x(300, 200);             // any size >= 4x4
    auto y = run_padded(net, x.cview(), ctx);  // reflect-pads to a multiple of 2, crops back

    Net::Cache cache;  // training: keeps exactly what backward needs
    prodeb::Tensor<1> xt(64, 64), yt(64, 64), dy(64, 64), dx(64, 64);
    net.forward_train(xt.cview(), yt.view(), cache, ctx);
    net.zero_grad();
    dy.fill(1.0f);  // dL/dy; backward may overwrite it
    net.backward(xt.cview(), yt.cview(), dy.view(), dx.view(), cache, ctx, GradMode::overwrite);
    std::printf("output %zux%zu, %zu parameters\n", y.height(), y.width(), parameter_count(net));
    return 0;
}
