// Which vector instruction set the SIMD kernels use: the best the CPU has, or the one
// named by the PENUMBRA_SIMD environment variable (scalar, sse2, avx2 or auto), for
// comparing the paths. Every path gives bit-identical results: the kernels do the same
// IEEE single-precision multiplies, adds and compares per lane, in the same order
// (no fused multiply-add, as the build's -ffp-contract=off policy requires), so the
// choice changes only speed.
//
// selectSimdPath() reads the variable and the CPU on every call (cheap; no cached
// state), so a caller can compare paths in one process.
#pragma once

/// Marks a function compiled for AVX2 (not FMA: nothing may be fused) inside a
/// baseline build; call it only when selectSimdPath() returns SimdPath::Avx2.
#if defined(__x86_64__) || defined(__i386__)
#define PENUMBRA_TARGET_AVX2 __attribute__((target("avx2")))
#endif

namespace penumbra {

enum class SimdPath { Scalar, Sse2, Avx2 };

/// The path for this process now. Throws InputError when PENUMBRA_SIMD names an
/// unknown path or one this CPU cannot run.
SimdPath selectSimdPath();
/// The best path this CPU (and build) supports.
SimdPath bestSimdPath();
/// "scalar", "sse2", "avx2".
const char* simdPathName(SimdPath path);

/// Whether prefetchForWrite asks for an exclusive line: on x86, whether the CPU has
/// PREFETCHW (CPUID 0x8000'0001 ECX bit 8; "3dnowprefetch" in Linux's
/// /proc/cpuinfo); elsewhere true (__builtin_prefetch(p, 1) is always safe). Read
/// once. A hint's availability, not a choice of results.
bool canPrefetchForWrite();

/// Asks for the cache line holding `p` in a writable (exclusive) state before the
/// stores that follow. On a buffer rewritten every frame whose lines the other
/// core read since (the rasterizer's vertices, read by every set-up chunk, and its
/// set-up triangles, read by every tile's task), each first store to a line
/// otherwise waits for the other core's copy to be invalidated; a read prefetch
/// does not help, as it fetches the line shared. A hint only: `p` need not point
/// at valid memory (only its address is used), it never faults and never changes a
/// result. Call it only when canPrefetchForWrite() is true.
inline void prefetchForWrite(const void* p) {
#if defined(__x86_64__) || defined(__i386__)
  asm volatile("prefetchw (%0)" : : "r"(p));
#else
  __builtin_prefetch(p, 1);
#endif
}

}  // namespace penumbra
