// SPDX-License-Identifier: MIT
// prodeb CLI — the network code of every model width, compiled once for the whole tool: the
// commands are compiled with PRODEB_MODEL_INSTANCES_ELSEWHERE, so loading a Model in one of
// them does not compile the four networks again (prodebnet/model.hpp).
#include <prodeb/prodebnet/model.hpp>

PRODEB_MODEL_INSTANCES()
