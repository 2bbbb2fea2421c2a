// SPDX-License-Identifier: MIT
// The network code of the model widths, compiled once for a program (part of the embedding
// example, not a program of its own). Nearly all of the code a program gets from prodeb is the
// network behind prodebnet::Model: compiled in each file that loads a model, it costs each of them
// about 25 s of gcc -O2 (all four widths). Here it is compiled once, and the program's other files
// are compiled with -DPRODEB_MODEL_INSTANCES_ELSEWHERE, which declares it extern: they compile in
// a few seconds (docs/embedded.md, "Compile time").
#include <prodeb/prodeb_inference.hpp>

PRODEB_MODEL_INSTANCES()  // the widths of this build: all of them, or only PRODEB_MODEL_WIDTH
