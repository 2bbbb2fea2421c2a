// SPDX-License-Identifier: MIT
// prodeb — what embedding inference needs and nothing else: load a ProDebNet model file (any
// supported width) into an immutable prodebnet::Model and compensate from any number of
// threads. No trainer, optimiser, evaluation harness, calibration, scene sampler or image
// file codecs. Generated as the single header single_include/prodeb/prodeb_inference.hpp.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/tensor.hpp"
#include "prodeb/thread_pool.hpp"
#include "prodeb/prodebnet/model.hpp"
