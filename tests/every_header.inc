// Generated list is not needed: this file names every public header (tests/test_headers.cpp
// checks that the list is complete).
#include "prodeb/config.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/aligned_buffer.hpp"
#include "prodeb/tensor.hpp"
#include "prodeb/image.hpp"
#include "prodeb/thread_pool.hpp"
#include "prodeb/prodeb.hpp"
