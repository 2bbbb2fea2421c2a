// SPDX-License-Identifier: MIT
// prodeb — configuration: version and the instruction-set-tagged ABI namespace.
//
// Every prodeb symbol lives in `prodeb::<abi>` where <abi> names the SIMD instruction set the
// translation unit was compiled for (an inline namespace, so users still write `prodeb::`).
// Two translation units compiled for different vector widths therefore produce different
// mangled names: passing a prodeb type between them is a link error, never a silent ODR
// violation with mismatched tensor layouts or kernels.
#pragma once

#define PRODEB_VERSION_MAJOR 0
#define PRODEB_VERSION_MINOR 1
#define PRODEB_VERSION_PATCH 0

// PRODEB_FORCE_SCALAR selects the portable scalar fallback instead of xsimd.
#if defined(PRODEB_FORCE_SCALAR)
#define PRODEB_ISA_NAME "scalar"
#define PRODEB_ABI_ISA_NAMESPACE abi_v0_scalar
#elif defined(__AVX512F__)
#define PRODEB_ISA_NAME "avx512"
#define PRODEB_ABI_ISA_NAMESPACE abi_v0_avx512
#elif defined(__AVX2__) && defined(__FMA__)
#define PRODEB_ISA_NAME "avx2+fma"
#define PRODEB_ABI_ISA_NAMESPACE abi_v0_avx2fma
#elif defined(__AVX__)
#define PRODEB_ISA_NAME "avx"
#define PRODEB_ABI_ISA_NAMESPACE abi_v0_avx
#elif defined(__SSE2__) || defined(_M_X64)
#define PRODEB_ISA_NAME "sse2"
#define PRODEB_ABI_ISA_NAMESPACE abi_v0_sse2
#elif defined(__ARM_NEON)
#define PRODEB_ISA_NAME "neon"
#define PRODEB_ABI_ISA_NAMESPACE abi_v0_neon
#else
#define PRODEB_ISA_NAME "scalar"
#define PRODEB_ABI_ISA_NAMESPACE abi_v0_scalar
#ifndef PRODEB_FORCE_SCALAR
#define PRODEB_FORCE_SCALAR 1
#endif
#endif

// Builds without threads or with one model width (PRODEB_NO_THREADS, PRODEB_MODEL_WIDTH) get their
// own namespace as well (abi_v0_neon_nothreads_w16, ...): their ThreadPool and model code differ, so
// such translation units must not mix with others.
#define PRODEB_ABI_CAT_(a, b) a##b
#define PRODEB_ABI_CAT(a, b) PRODEB_ABI_CAT_(a, b)
#if defined(PRODEB_NO_THREADS)
#define PRODEB_ABI_THREADS_NAMESPACE PRODEB_ABI_CAT(PRODEB_ABI_ISA_NAMESPACE, _nothreads)
#else
#define PRODEB_ABI_THREADS_NAMESPACE PRODEB_ABI_ISA_NAMESPACE
#endif
#if defined(PRODEB_MODEL_WIDTH)
#define PRODEB_ABI_NAMESPACE PRODEB_ABI_CAT(PRODEB_ABI_THREADS_NAMESPACE, PRODEB_ABI_CAT(_w, PRODEB_MODEL_WIDTH))
#else
#define PRODEB_ABI_NAMESPACE PRODEB_ABI_THREADS_NAMESPACE
#endif

// Errors are C++ exceptions throughout (a named problem, never a silent clamp): a build with them
// off would fail on the first throw with a less helpful message.
#if !defined(__cpp_exceptions) && !defined(__EXCEPTIONS)
#error "prodeb reports errors as C++ exceptions: build with exceptions on (-fexceptions)"
#endif

// Fully unrolls a loop over a register block (accumulators indexed by compile-time counts).
// GCC unrolls such loops at -O3 but not at -O2 (CMake's RelWithDebInfo), where the
// accumulators then live in memory and the kernels run 3x slower; the pragma makes the
// speed independent of the optimisation level. Clang honours the same pragma.
// PRODEB_ALWAYS_INLINE does the same for the small compile-time helpers (lambdas over index
// sequences) that a register block is built from: not inlined, their arrays go through memory.
// Sanitizer builds check memory and races, not speed, and there the forced unrolling is what
// clang's compile time goes to (ASan instruments every unrolled access: a kernel test takes 262 s
// forced and 30 s not), so they leave the loops to the optimiser; PRODEB_FORCE_UNROLL=0 or 1 decides
// it explicitly.
#if !defined(PRODEB_FORCE_UNROLL)
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define PRODEB_FORCE_UNROLL 0
#endif
#endif
#if !defined(PRODEB_FORCE_UNROLL) && (defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__))
#define PRODEB_FORCE_UNROLL 0
#endif
#if !defined(PRODEB_FORCE_UNROLL)
#define PRODEB_FORCE_UNROLL 1
#endif
#endif
#if defined(__GNUC__) && PRODEB_FORCE_UNROLL
#define PRODEB_UNROLL _Pragma("GCC unroll 32")
#define PRODEB_ALWAYS_INLINE __attribute__((always_inline))
#else
#define PRODEB_UNROLL
#define PRODEB_ALWAYS_INLINE
#endif

#define PRODEB_BEGIN_NAMESPACE \
    namespace prodeb {         \
    inline namespace PRODEB_ABI_NAMESPACE {
#define PRODEB_END_NAMESPACE \
    }                        \
    }

PRODEB_BEGIN_NAMESPACE
/// Name of the instruction set this translation unit's kernels use ("avx512", "sse2", ...).
inline constexpr const char* isa_name = PRODEB_ISA_NAME;
inline constexpr int version_major = PRODEB_VERSION_MAJOR;
inline constexpr int version_minor = PRODEB_VERSION_MINOR;
inline constexpr int version_patch = PRODEB_VERSION_PATCH;
PRODEB_END_NAMESPACE
