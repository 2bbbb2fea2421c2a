// SPDX-License-Identifier: MIT
#include "every_header.inc"
int prodeb_every_header_b() { return prodeb::version_minor; }
