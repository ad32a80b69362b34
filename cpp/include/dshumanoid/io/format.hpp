#pragma once
// Numbers in error messages: six significant digits ("0.1", "-2", "nan", "1e+300").

#include <cstdio>
#include <string>

namespace dshumanoid {

inline std::string format_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", v);
  return buffer;
}

}  // namespace dshumanoid
