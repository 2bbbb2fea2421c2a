// SPDX-License-Identifier: MIT
// prodeb — how image I/O reports a bad file: std::runtime_error naming the file and the problem.
#pragma once

#include "prodeb/config.hpp"

#include <stdexcept>
#include <string>

PRODEB_BEGIN_NAMESPACE
namespace io_detail {

/// Throws std::runtime_error("prodeb: '<name>': <problem>").
[[noreturn]] inline void fail(const std::string& name, const std::string& problem) {
    throw std::runtime_error("prodeb: '" + name + "': " + problem);
}

}  // namespace io_detail
PRODEB_END_NAMESPACE
