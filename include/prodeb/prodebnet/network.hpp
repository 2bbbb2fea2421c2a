// SPDX-License-Identifier: MIT
// prodeb — ProDebNet (docs/design.md §2): the dual-generator U-Net, as a type.
//
// Two streams run side by side: the main generator M (input R) and the sub generator S
// (input T). Every M layer reads cat(its own input, S's input to the same layer) (feature
// injection: nn::Inject), each U-Net level concatenates the up-sampled maps with the maps it
// kept on each stream (nn::Skip), pooling acts on both streams (nn::Pool). Forward and
// backward, the copy-free placement of every concatenation, the parameter names
// (m1 … m12, s1 … s12, p_head, t_head) and the channel checks all follow from the type
// below; nothing about the topology is written anywhere else.
//
// The network is an ordinary nn::Layer: input [R | T] (2 channels), output P̂ (ProDebNet) or
// [P̂ | T̂] (ProDebNetTraining, which adds the sub generator's T̂ head for the loss).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/conv3x3.hpp"
#include "prodeb/nn/two_stream.hpp"
#include "prodeb/nn/upconv2.hpp"

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

using nn::Heads;
using nn::Inject;
using nn::Pool;
using nn::Skip;
/// relu(conv3(x; I→O)), relu(up2(x; I→O)) and sigmoid(conv3(x; I→1)) of docs/design.md §2.
template <std::size_t I, std::size_t O>
using conv3 = nn::Typed<nn::Conv3x3, I, O, nn::act::ReLU>;
template <std::size_t I, std::size_t O>
using up2 = nn::Typed<nn::UpConv2, I, O, nn::act::ReLU>;
template <std::size_t I>
using head = nn::Typed<nn::Conv3x3, I, 1, nn::act::Sigmoid>;

/// ProDebNet at width C with the given output heads. Comments: layer names and resolution.
template <std::size_t C, class T, class OutputHeads>
using ProDebNetWith = nn::TwoStream<1, 1, T,                        // [R | T]
    Inject<conv3<2, C>, conv3<1, C>>,                               // m1 | s1                     H
    Skip<Inject<conv3<2 * C, C>, conv3<C, C>>,                      // m2 | s2, kept for the skip
         Pool,
         Inject<conv3<2 * C, 2 * C>, conv3<C, 2 * C>>,              // m3 | s3                     H/2
         Skip<Inject<conv3<4 * C, 2 * C>, conv3<2 * C, 2 * C>>,     // m4 | s4, kept for the skip
              Pool,
              Inject<conv3<4 * C, 4 * C>, conv3<2 * C, 4 * C>>,     // m5 | s5                     H/4
              Inject<conv3<8 * C, 4 * C>, conv3<4 * C, 4 * C>>,     // m6 | s6
              Inject<up2<8 * C, 2 * C>, up2<4 * C, 2 * C>>>,        // m7 | s7, then [m7 m4 | s7 s4] H/2
         Inject<conv3<8 * C, 2 * C>, conv3<4 * C, 2 * C>>,          // m8 | s8
         Inject<conv3<4 * C, 2 * C>, conv3<2 * C, 2 * C>>,          // m9 | s9
         Inject<up2<4 * C, C>, up2<2 * C, C>>>,                     // m10 | s10, then [m10 m2 | s10 s2] H
    Inject<conv3<4 * C, C>, conv3<2 * C, C>>,                       // m11 | s11
    Inject<conv3<2 * C, C>, conv3<C, C>>,                           // m12 | s12
    OutputHeads>;                                                   // P̂ (| T̂)

/// Deployment network: [R | T] -> P̂.
template <std::size_t C, class T = float>
using ProDebNet = ProDebNetWith<C, T, Heads<head<2 * C>>>;
/// Training network: [R | T] -> [P̂ | T̂].
template <std::size_t C, class T = float>
using ProDebNetTraining = ProDebNetWith<C, T, Heads<head<2 * C>, head<C>>>;

/// The base width C of a ProDebNet type (the channel count of m1).
template <class Net>
inline constexpr std::size_t width_of = Net::body_type::template layer_type<0>::out_main;

}  // namespace prodebnet
PRODEB_END_NAMESPACE
