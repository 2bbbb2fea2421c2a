// SPDX-License-Identifier: MIT
// The network code behind prodebnet::Model, compiled once per test program: the suites are
// compiled with PRODEB_MODEL_INSTANCES_ELSEWHERE (prodebnet/model.hpp), so each file that loads
// a model does not compile the four networks again. <prodeb/prodeb.hpp> is the header or the
// single header, whichever the program is built against.
#include <prodeb/prodeb.hpp>

PRODEB_MODEL_INSTANCES()
