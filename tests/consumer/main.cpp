// SPDX-License-Identifier: MIT
#include <prodeb/prodeb.hpp>
#include <cstdio>

int main() {
    using namespace prodeb::nn;
    Sequential<Conv3x3<1, 4, act::ReLU>, MaxPool2, UpConv2<4, 1, act::Sigmoid>> net;
    he_initialise(net, 1);
    prodeb::Tensor<1> x(8, 8);
    auto y = run_padded(net, x.cview());
    std::printf("consumer ok: %zux%zu (%s)\n", y.height(), y.width(), prodeb::isa_name);
    return y.height() == 8 ? 0 : 1;
}
