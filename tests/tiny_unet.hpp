// SPDX-License-Identifier: MIT
// A small U-Net for tests: two levels of pooling, up-convolution, skip connections and concat.
#pragma once
#include "prodeb/prodeb.hpp"

namespace test_nets {
using namespace prodeb::nn;
template <class T>
using TinyUNet = Sequential<                                  //
    Conv3x3<1, 4, act::ReLU, T>, Conv3x3<4, 4, act::ReLU, T>,  // level 0
    Concat<Sequential<MaxPool2, Conv3x3<4, 8, act::ReLU, T>,   // level 1
                      Concat<Sequential<MaxPool2, Conv3x3<8, 8, act::ReLU, T>, UpConv2<8, 8, act::ReLU, T>>, Identity>,
                      Conv3x3<16, 8, act::ReLU, T>, UpConv2<8, 4, act::ReLU, T>>,
           Identity>,
    Conv3x3<8, 4, act::ReLU, T>, Conv3x3<4, 1, act::Sigmoid, T>>;
}  // namespace test_nets
