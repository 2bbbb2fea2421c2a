// prodeb — the neural-network micro-framework: layers as types, composition, autodiff.
#pragma once

#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/nn/workspace.hpp"
#include "prodeb/nn/kernels/planes.hpp"
#include "prodeb/nn/kernels/conv3x3.hpp"
#include "prodeb/nn/kernels/upconv2.hpp"
#include "prodeb/nn/conv3x3.hpp"
#include "prodeb/nn/upconv2.hpp"
#include "prodeb/nn/maxpool2.hpp"
#include "prodeb/nn/elementwise.hpp"
#include "prodeb/nn/concat.hpp"
#include "prodeb/nn/sequential.hpp"
#include "prodeb/nn/init.hpp"
#include "prodeb/nn/gradient_check.hpp"
#include "prodeb/nn/run_padded.hpp"
#include "prodeb/nn/serialize.hpp"
