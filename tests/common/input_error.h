#pragma once
/// Test helper: the message of the InputError that `f` throws, or "" if it throws none, so
/// tests can check that a message names the file, key and value.
#include <string>

#include "core/error.h"

namespace cropsim::testing {

template <typename F>
std::string InputErrorOf(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace cropsim::testing
