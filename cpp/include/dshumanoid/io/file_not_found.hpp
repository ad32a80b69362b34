#pragma once
// A file or folder that does not exist. A std::invalid_argument for C++ callers (like every bad
// input); the bindings raise it as Python's FileNotFoundError, as open() does.

#include <stdexcept>
#include <string>

namespace dshumanoid {

struct FileNotFound : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

}  // namespace dshumanoid
