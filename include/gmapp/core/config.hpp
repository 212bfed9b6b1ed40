// gmapp/core/config.hpp — the host/device annotation and build-time facts.
// Public headers never include CUDA headers: GMAPP_HD expands to __host__ __device__ only
// when the translation unit is compiled by nvcc.
#pragma once

#if defined(__CUDACC__)
#define GMAPP_HD __host__ __device__
#define GMAPP_DEVICE_CODE 1
#else
#define GMAPP_HD
#endif

#if defined(__CUDA_ARCH__)
#define GMAPP_ON_DEVICE 1
#endif

// The formula layer (vector ops, heuristics) must inline into the force loops: a call that passes
// SIMD packs through memory costs more than the arithmetic it wraps.
#if defined(__CUDACC__)
#define GMAPP_INLINE __forceinline__
#elif defined(__GNUC__) || defined(__clang__)
#define GMAPP_INLINE __attribute__((always_inline)) inline
#else
#define GMAPP_INLINE inline
#endif

// A rarely taken path that must stay out of the hot loop's registers and code.
#if defined(__CUDACC__)
#define GMAPP_NOINLINE __noinline__
#elif defined(__GNUC__) || defined(__clang__)
#define GMAPP_NOINLINE __attribute__((noinline))
#else
#define GMAPP_NOINLINE
#endif

#define GMAPP_VERSION_MAJOR 0
#define GMAPP_VERSION_MINOR 1
#define GMAPP_VERSION_PATCH 0
