// SPDX-License-Identifier: MIT
// prodeb — the stb_image / stb_image_write codecs behind PNG, JPEG and BMP I/O (internal).
//
// prodeb is header-only, so stb is compiled into every translation unit that includes this
// header, as `static` functions (STB_IMAGE_STATIC): each TU gets a private copy and no
// definition can clash at link time. Only the PNG, JPEG and BMP decoders are compiled
// (smaller code, less attack surface; PGM/PPM/PFM have prodeb's own parsers), and no
// FILE*-based entry points: prodeb reads and writes files itself (atomic writes).
//
// If a translation unit includes <stb_image.h> / <stb_image_write.h> BEFORE any prodeb
// header, prodeb uses those declarations instead and the program must provide their
// implementation (STB_IMAGE_IMPLEMENTATION in one .cpp, as stb documents). Including
// stb's headers AFTER prodeb in the same TU gets prodeb's static copy; do not define
// STB_IMAGE_IMPLEMENTATION / STB_IMAGE_WRITE_IMPLEMENTATION there.
//
// In prodeb's own copy, stb_image's consistency checks (STBI_ASSERT) stay on in every build and
// throw StbAssertionFailure instead of aborting (or, under NDEBUG, of going on with corrupt state):
// Debian's stb_image 2.27 fails one on crafted JPEG Huffman data (found by tests/fuzz/), where a
// release build would index its tables out of range. Its allocations are tracked while a decode
// runs (StbDecodeScope), so a decode abandoned that way frees everything it allocated, and
// zeroed (the assertion came from tables stb left uninitialised: a scan used a Huffman table no
// segment had defined; check_jpeg refuses such files before stb sees them).
#pragma once

#include "prodeb/config.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace io_detail {

/// A failed consistency check inside stb_image: the file is corrupt in a way stb did not expect.
struct StbAssertionFailure : std::runtime_error {
    using std::runtime_error::runtime_error;
};

/// stb_image's live allocations on this thread while a StbDecodeScope is open (null otherwise).
inline std::vector<void*>*& stb_live_allocations() {
    thread_local std::vector<void*>* live = nullptr;
    return live;
}
inline void* stb_malloc(std::size_t n) {
    void* p = std::calloc(1, n);  // zeroed: no decoder path can read memory a previous decode left
    if (p && stb_live_allocations()) stb_live_allocations()->push_back(p);
    return p;
}
/// Where `p` is in the live list (its size when it is not there, or no scope is open).
inline std::size_t stb_live_slot(const std::vector<void*>* live, const void* p) {
    if (!live) return 0;
    return static_cast<std::size_t>(std::find(live->begin(), live->end(), p) - live->begin());
}
inline void stb_forget(void* p) {
    std::vector<void*>* live = stb_live_allocations();
    const std::size_t slot = stb_live_slot(live, p);
    if (live && slot < live->size()) live->erase(live->begin() + std::ptrdiff_t(slot));
}
inline void* stb_realloc(void* p, std::size_t n) {
    std::vector<void*>* live = stb_live_allocations();
    const std::size_t slot = p ? stb_live_slot(live, p) : (live ? live->size() : 0);  // before realloc: p is invalid after
    void* q = std::realloc(p, n);
    if (q && live) {
        if (slot < live->size()) (*live)[slot] = q;
        else live->push_back(q);
    }
    return q;
}
inline void stb_free(void* p) {
    if (p) stb_forget(p);
    std::free(p);
}
[[noreturn]] inline void stb_assertion_failed(const char* check) {
    throw StbAssertionFailure(std::string("the decoder's consistency check failed (") + check + ")");
}

/// Tracks stb_image's allocations on this thread while it lives; what is still allocated when it
/// ends without keep() (a decode abandoned by an exception) is freed. Scopes do not nest.
class StbDecodeScope {
public:
    StbDecodeScope() { stb_live_allocations() = &live_; }
    StbDecodeScope(const StbDecodeScope&) = delete;
    StbDecodeScope& operator=(const StbDecodeScope&) = delete;
    /// The decode succeeded: what it returned belongs to the caller.
    void keep() noexcept { live_.clear(); }
    ~StbDecodeScope() {
        stb_live_allocations() = nullptr;
        for (void* p : live_) std::free(p);
    }

private:
    std::vector<void*> live_;
};

}  // namespace io_detail
PRODEB_END_NAMESPACE

#if __has_include(<stb/stb_image.h>)
#define PRODEB_STB_IMAGE_HEADER <stb/stb_image.h>
#define PRODEB_STB_IMAGE_WRITE_HEADER <stb/stb_image_write.h>
#else
#define PRODEB_STB_IMAGE_HEADER <stb_image.h>
#define PRODEB_STB_IMAGE_WRITE_HEADER <stb_image_write.h>
#endif

// stb's own code is not written for -Wall -Wextra -Wpedantic (-Werror) or stricter user
// flags: silence everything inside it, and only there.
#if defined(__clang__)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Weverything"
#elif defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpragmas"  // older gcc: unknown names below are fine
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-variable"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wfloat-conversion"
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wuseless-cast"
#pragma GCC diagnostic ignored "-Wcast-qual"
#pragma GCC diagnostic ignored "-Wcast-align"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#pragma GCC diagnostic ignored "-Wtype-limits"
#pragma GCC diagnostic ignored "-Wzero-as-null-pointer-constant"
#pragma GCC diagnostic ignored "-Wmisleading-indentation"
#pragma GCC diagnostic ignored "-Wduplicated-branches"
#pragma GCC diagnostic ignored "-Wnull-dereference"
#pragma GCC diagnostic ignored "-Wswitch-default"
#pragma GCC diagnostic ignored "-Wswitch-enum"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wstrict-overflow"
#pragma GCC diagnostic ignored "-Warith-conversion"
#pragma GCC diagnostic ignored "-Wundef"
#pragma GCC diagnostic ignored "-Wextra-semi"
#pragma GCC diagnostic ignored "-Wunused-macros"
#endif

#ifndef STBI_INCLUDE_STB_IMAGE_H
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#define STBI_ONLY_JPEG
#define STBI_ONLY_BMP
#define STBI_NO_STDIO
#define STBI_NO_LINEAR
#define STBI_NO_HDR
#define STBI_ASSERT(x) ((x) ? (void)0 : ::prodeb::io_detail::stb_assertion_failed(#x))
#define STBI_MALLOC(sz) ::prodeb::io_detail::stb_malloc(sz)
#define STBI_REALLOC(p, newsz) ::prodeb::io_detail::stb_realloc(p, newsz)
#define STBI_FREE(p) ::prodeb::io_detail::stb_free(p)
#include PRODEB_STB_IMAGE_HEADER
#undef STB_IMAGE_IMPLEMENTATION
#define PRODEB_STB_IMAGE_OWN_COPY 1  // prodeb's static copy: the *_thread setters exist

#endif

#ifndef INCLUDE_STB_IMAGE_WRITE_H
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include PRODEB_STB_IMAGE_WRITE_HEADER
#undef STB_IMAGE_WRITE_IMPLEMENTATION
#endif

#if defined(__clang__)
#pragma clang diagnostic pop
#elif defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#undef PRODEB_STB_IMAGE_HEADER
#undef PRODEB_STB_IMAGE_WRITE_HEADER
