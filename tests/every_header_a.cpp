// SPDX-License-Identifier: MIT
// Includes every public header in one translation unit (see every_header_b.cpp): any
// non-inline definition in a header would break the link of prodeb_tests.
#include "every_header.inc"
int prodeb_every_header_a() { return prodeb::version_major; }
