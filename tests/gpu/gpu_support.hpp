// What every GPU test needs: the skip without a device, with the reason.
#pragma once

#include <gtest/gtest.h>

#include "gmapp/exec/policy.hpp"

#define GMAPP_NEED_GPU() \
  if (!::gmapp::exec::cuda_available()) GTEST_SKIP() << "no CUDA device: " << ::gmapp::exec::cuda_unavailable_reason()
