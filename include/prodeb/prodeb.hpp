// prodeb — umbrella header: includes the whole library.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/aligned_buffer.hpp"
#include "prodeb/tensor.hpp"
#include "prodeb/image.hpp"
#include "prodeb/thread_pool.hpp"
#include "prodeb/metrics/psnr.hpp"
#include "prodeb/metrics/ssim.hpp"
#include "prodeb/nn.hpp"
