// gmapp/core/error.hpp — the one exception type of the host API.
// Device code never throws; host entry points validate their inputs and throw gmapp::Error with a
// message naming the input and the problem.
#pragma once

#include <stdexcept>
#include <string>

namespace gmapp {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace gmapp
