// CUDA side of the build: device discovery now; the force kernels come with the CUDA backend.
// The heuristic formulas are instantiated in device code here, so every CI build proves that the
// one-source formulas compile for the GPU.
#include <cuda_runtime.h>

#include <string>

#include "gmapp/exec/policy.hpp"
#include "gmapp/heuristics/list.hpp"

namespace gmapp::exec {

namespace {
template <class H>
__global__ void formula_compile_check(const float* in, float* out) {
  const AgentView<float> a = make_agent_view<float>(Vec3<float>(in[0], in[1], in[2]), Vec3<float>(in[3], in[4], in[5]),
                                                    Vec3<float>(in[6], in[7], in[8]), in[9], in[10], in[11], in[12], 7u);
  SphereView<float> s;
  s.c = Vec3<float>(in[13], in[14], in[15]);
  s.r = in[16];
  s.nn = Vec3<float>(in[17], in[18], in[19]);
  const PairGeometry<float> g = pair_geometry(a, s);
  const Vec3<float> f = g.active ? contribution<H>(a, s, g) : Vec3<float>();
  out[0] = f.x;
  out[1] = f.y;
  out[2] = f.z;
}

#define GMAPP_X_KERNEL(T, id) template __global__ void formula_compile_check<T>(const float*, float*);
GMAPP_HEURISTICS(GMAPP_X_KERNEL)
#undef GMAPP_X_KERNEL

std::string probe() {
  int n = 0;
  const cudaError_t e = cudaGetDeviceCount(&n);
  if (e != cudaSuccess) return std::string("no usable CUDA device (") + cudaGetErrorString(e) + ")";
  if (n == 0) return "no CUDA device present";
  return {};
}
}  // namespace

bool cuda_available() { return cuda_unavailable_reason().empty(); }
std::string cuda_unavailable_reason() {
  static const std::string reason = probe();
  return reason;
}

}  // namespace gmapp::exec
