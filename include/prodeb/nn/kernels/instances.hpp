// SPDX-License-Identifier: MIT
// prodeb — the kernels' entry points for fp32 with the activations the layers fuse, as one list of
// explicit instantiations: compiled once in a program's instance file (PRODEB_MODEL_INSTANCES() of
// prodebnet/model.hpp expands this list too) and declared extern everywhere else when
// PRODEB_MODEL_INSTANCES_ELSEWHERE is defined. The kernels do not depend on the network's width and
// are most of its compile time; the entry points are not inline, so `extern template` keeps them
// out of a file (an inline function would still be instantiated there to be inlined). Combinations
// not listed (double, other activations: the gradient checks) are instantiated where used.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/kernels/conv3x3.hpp"
#include "prodeb/nn/kernels/conv3x3_int8.hpp"
#include "prodeb/nn/kernels/conv3x3_winograd.hpp"
#include "prodeb/nn/kernels/conv3x3_winograd2d.hpp"
#include "prodeb/nn/kernels/upconv2.hpp"

#define PRODEB_DETAIL_KERNELS_P(T) ::prodeb::nn::kernels::Planes<T>
// A convolution's three algorithms with the fused activation A.
#define PRODEB_DETAIL_CONV3X3_INSTANCES(KEYWORD, A)                                                                                 \
    KEYWORD template void prodeb::nn::kernels::conv3x3_forward<float, A>(PRODEB_DETAIL_KERNELS_P(const float), PRODEB_DETAIL_KERNELS_P(float), \
                                                                         const float*, const float*, bool);                          \
    KEYWORD template void prodeb::nn::kernels::conv3x3_winograd_forward<float, 4, A>(                                                \
        PRODEB_DETAIL_KERNELS_P(const float), PRODEB_DETAIL_KERNELS_P(float), const float*, const float*,                            \
        const ::prodeb::nn::kernels::WinogradPlan<float, 4>&, float*, bool);                                                         \
    KEYWORD template void prodeb::nn::kernels::conv3x3_winograd2d_forward<float, A>(                                                 \
        PRODEB_DETAIL_KERNELS_P(const float), PRODEB_DETAIL_KERNELS_P(float), const float*, const float*,                            \
        const ::prodeb::nn::kernels::Winograd2DPlan<float>&, float*, bool);
#define PRODEB_DETAIL_INT8_UPCONV_INSTANCES(KEYWORD, A)                                                                             \
    KEYWORD template bool prodeb::nn::kernels::conv3x3_int8_forward_banded<A>(                                                       \
        PRODEB_DETAIL_KERNELS_P(const float), const float*, PRODEB_DETAIL_KERNELS_P(float), const std::int32_t*, const float*,        \
        const float*, const ::prodeb::nn::kernels::Int8Bands&, std::uint8_t*, std::size_t*);                                                \
    KEYWORD template void prodeb::nn::kernels::upconv2_forward<float, A>(PRODEB_DETAIL_KERNELS_P(const float), PRODEB_DETAIL_KERNELS_P(float), \
                                                                         const float*, const float*);
/// Every listed entry point, each preceded by KEYWORD (nothing: the definitions; extern: the declarations).
#define PRODEB_DETAIL_KERNEL_INSTANCES(KEYWORD)                                                                                      \
    PRODEB_DETAIL_CONV3X3_INSTANCES(KEYWORD, ::prodeb::nn::act::Identity)                                                            \
    PRODEB_DETAIL_CONV3X3_INSTANCES(KEYWORD, ::prodeb::nn::act::ReLU)                                                                \
    PRODEB_DETAIL_CONV3X3_INSTANCES(KEYWORD, ::prodeb::nn::act::Sigmoid)                                                             \
    PRODEB_DETAIL_INT8_UPCONV_INSTANCES(KEYWORD, ::prodeb::nn::act::Identity)                                                        \
    PRODEB_DETAIL_INT8_UPCONV_INSTANCES(KEYWORD, ::prodeb::nn::act::ReLU)                                                            \
    KEYWORD template void prodeb::nn::kernels::conv3x3_weight_grad<float>(PRODEB_DETAIL_KERNELS_P(const float),                      \
                                                                          PRODEB_DETAIL_KERNELS_P(const float), float*, float*);     \
    KEYWORD template void prodeb::nn::kernels::pack_conv3x3<float>(const float*, std::size_t, std::size_t, bool, float*);            \
    KEYWORD template void prodeb::nn::kernels::pack_conv3x3_winograd<float, 4>(const float*, std::size_t, std::size_t, bool, float*); \
    KEYWORD template void prodeb::nn::kernels::pack_conv3x3_winograd2d<float>(const float*, std::size_t, std::size_t, bool, float*);  \
    KEYWORD template void prodeb::nn::kernels::split_phases<float>(PRODEB_DETAIL_KERNELS_P(const float), PRODEB_DETAIL_KERNELS_P(float)); \
    KEYWORD template void prodeb::nn::kernels::upconv2_input_grad<float>(PRODEB_DETAIL_KERNELS_P(const float), PRODEB_DETAIL_KERNELS_P(float), \
                                                                         const float*, bool);                                        \
    KEYWORD template void prodeb::nn::kernels::upconv2_weight_grad<float>(PRODEB_DETAIL_KERNELS_P(const float),                      \
                                                                          PRODEB_DETAIL_KERNELS_P(const float), float*, float*);

#if defined(PRODEB_MODEL_INSTANCES_ELSEWHERE)
PRODEB_DETAIL_KERNEL_INSTANCES(extern)
#endif
