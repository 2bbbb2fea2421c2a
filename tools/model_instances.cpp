// SPDX-License-Identifier: MIT
// The network code of every model width and the kernels' fp32 entry points, compiled once for the
// tool and the test programs (the object library prodeb_model_instances, CMakeLists.txt): they are
// compiled with PRODEB_MODEL_INSTANCES_ELSEWHERE, so a file that loads a Model or runs a network
// does not compile that code again (prodebnet/model.hpp).
#include <prodeb/prodebnet/model.hpp>

PRODEB_MODEL_INSTANCES()
