// SPDX-License-Identifier: MIT
// Must NOT compile: the second layer expects 5 channels but the first produces 4.
// Built with -DPRODEB_EXPECT_OK it is the control that must compile (so the failure test
// can only pass for the intended reason).
#include "prodeb/prodeb.hpp"

using namespace prodeb::nn;
#if defined(PRODEB_EXPECT_OK)
using Net = Sequential<Conv3x3<1, 4, act::ReLU>, MaxPool2, Conv3x3<4, 2>>;
#else
using Net = Sequential<Conv3x3<1, 4, act::ReLU>, MaxPool2, Conv3x3<5, 2>>;
#endif

int main() {
    Net net;
    return static_cast<int>(Net::out_channels) - 2 + static_cast<int>(sizeof(net) == 0);
}
