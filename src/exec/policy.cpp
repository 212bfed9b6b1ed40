#include "gmapp/exec/policy.hpp"

#include <string>

#include "gmapp/core/error.hpp"

namespace gmapp::exec {

const char* to_string(Backend b) {
  switch (b) {
    case Backend::cpu_scalar: return "scalar";
    case Backend::cpu_scalar_double: return "scalar_double";
    case Backend::cpu_simd: return "simd";
    case Backend::cpu_grid: return "grid";
    case Backend::cuda: return "cuda";
    case Backend::cuda_alg1: return "cuda_alg1";
    case Backend::cuda_brute: return "cuda_brute";
    case Backend::cuda_grid: return "cuda_grid";
  }
  return "?";
}

const char* to_string(SimdTarget t) {
  switch (t) {
    case SimdTarget::best: return "best";
    case SimdTarget::sse2: return "sse2";
    case SimdTarget::avx2: return "avx2";
    case SimdTarget::avx512: return "avx512";
  }
  return "?";
}

Backend backend_from_name(const std::string& name) {
  for (Backend b : {Backend::cpu_scalar, Backend::cpu_scalar_double, Backend::cpu_simd, Backend::cpu_grid, Backend::cuda,
                    Backend::cuda_alg1, Backend::cuda_brute, Backend::cuda_grid})
    if (name == to_string(b)) return b;
  throw Error("unknown backend '" + name +
              "' (valid: scalar, scalar_double, simd, grid, cuda, cuda_alg1, cuda_brute, cuda_grid)");
}

std::vector<SimdTarget> simd_targets_available() {
  std::vector<SimdTarget> v{SimdTarget::sse2};
#if defined(__x86_64__) || defined(__i386__)
#if defined(GMAPP_HAVE_AVX2_TARGET)
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) v.push_back(SimdTarget::avx2);
#endif
#if defined(GMAPP_HAVE_AVX512_TARGET)
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512dq"))
    v.push_back(SimdTarget::avx512);
#endif
#endif
  return v;
}

SimdTarget simd_target_resolved(SimdTarget requested) {
  if (requested != SimdTarget::best) return requested;
  return simd_targets_available().back();
}

int simd_lanes(SimdTarget t) {
  switch (simd_target_resolved(t)) {
    case SimdTarget::avx512: return 16;
    case SimdTarget::avx2: return 8;
    default: return 4;
  }
}

#if !defined(GMAPP_WITH_CUDA)
bool cuda_available() { return false; }
std::string cuda_unavailable_reason() { return "gmapp was built without CUDA (GMAPP_WITH_CUDA=OFF)"; }
#endif

}  // namespace gmapp::exec
