// SPDX-License-Identifier: MIT
// prodeb — the arithmetic of inference: fp32, or int8 where the CPU has it.
//
// A Context carries the precision its passes use (Context::precision; fp32 by default). In int8,
// every Conv3x3 whose input is non-negative and that has at least 4 input channels and a ReLU or
// no activation runs the int8 kernel (kernels/conv3x3_int8.hpp); everything else — the thin first
// layers, the sigmoid heads, the up-convolutions, pooling — stays fp32, and so does every layer
// on a CPU without the int8 instructions. Training always runs in fp32.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/kernels/conv3x3_int8.hpp"

#include <stdexcept>
#include <string>
#include <string_view>

PRODEB_BEGIN_NAMESPACE
namespace nn {

enum class Precision { fp32, int8 };

/// A requested precision: one of them, or the fastest this CPU has (automatic).
enum class PrecisionRequest { fp32, int8, automatic };

inline const char* to_string(Precision p) { return p == Precision::int8 ? "int8" : "fp32"; }

/// Whether this CPU runs p's kernels (fp32 everywhere; int8 on x86-64 with AVX-512 VNNI).
inline bool precision_supported(Precision p) { return p == Precision::fp32 || kernels::int8_supported(); }

/// The precision a request gives on this CPU: automatic is int8 where supported, else fp32; a request
/// for int8 on a CPU without it is an error naming the instructions it needs.
inline Precision resolve(PrecisionRequest r) {
    switch (r) {
        case PrecisionRequest::fp32: return Precision::fp32;
        case PrecisionRequest::int8:
            if (!precision_supported(Precision::int8))
                throw std::runtime_error("prodeb: int8 precision needs an x86-64 CPU with AVX-512 VNNI (F, BW, VNNI); this one has not: use fp32 or auto");
            return Precision::int8;
        case PrecisionRequest::automatic: break;
    }
    return precision_supported(Precision::int8) ? Precision::int8 : Precision::fp32;
}

/// "fp32", "int8" or "auto"; anything else is an error naming the accepted values.
inline PrecisionRequest parse_precision(std::string_view s) {
    if (s == "fp32") return PrecisionRequest::fp32;
    if (s == "int8") return PrecisionRequest::int8;
    if (s == "auto") return PrecisionRequest::automatic;
    throw std::invalid_argument("unknown precision '" + std::string(s) + "' (expected fp32, int8 or auto)");
}

}  // namespace nn
PRODEB_END_NAMESPACE
