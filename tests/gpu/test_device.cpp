// GPU machine checks (label gpu). Where no CUDA device is present they are skipped with the reason.
#include <gtest/gtest.h>

#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/force_engine.hpp"

namespace gmapp::exec {
namespace {

TEST(Gpu, DeviceIsFoundAndTheCudaPolicyExplainsItself) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device: " << cuda_unavailable_reason();
  EXPECT_TRUE(cuda_unavailable_reason().empty());
  // The force kernels come with the CUDA issue; until then the policy must say so, not crash.
  try {
    ForceEngine e(cuda);
    FAIL() << "exec::cuda constructed without kernels";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("not part of this build yet"), std::string::npos) << err.what();
  }
}

}  // namespace
}  // namespace gmapp::exec
