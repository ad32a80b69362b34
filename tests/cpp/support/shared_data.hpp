#pragma once
// The shared datasets beside the repository (read, never copied into it): the folder named by the
// environment variable DSH_SHARED_DATA at run time, else the one configured as DSH_SHARED_DATA_DIR
// (default ../shared/data). A test that needs one calls DSH_REQUIRE_SHARED_DATA(sub) first (or in
// its fixture's SetUp): it skips with the reason when <folder>/<sub> is missing, and fails instead
// when CI is "true" (case-insensitive), since CI has the data and must run everything.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <string>

#ifndef DSH_SHARED_DATA_DIR
#error "DSH_SHARED_DATA_DIR must be defined for this test (tests/cpp/CMakeLists.txt)"
#endif

namespace dsh_test {

inline std::filesystem::path shared_data_root() {
  const char* env = std::getenv("DSH_SHARED_DATA");
  return (env && *env) ? std::filesystem::path(env) : std::filesystem::path(DSH_SHARED_DATA_DIR);
}

inline std::filesystem::path shared_data_path(const std::string& sub) {
  return (shared_data_root() / sub).lexically_normal();  // "repo/../shared/data" reads as "shared/data"
}

inline bool ci_is_true() {
  const char* env = std::getenv("CI");
  std::string value = env ? env : "";
  std::transform(value.begin(), value.end(), value.begin(), [](unsigned char c) { return std::tolower(c); });
  return value == "true";
}

// Empty when the folder exists, else what is missing and how to provide it.
inline std::string shared_data_missing(const std::string& sub) {
  const std::filesystem::path dir = shared_data_path(sub);
  if (std::filesystem::is_directory(dir)) return "";
  return "shared data folder " + dir.string() + " not found: set DSH_SHARED_DATA to the folder that holds '" + sub +
         "' (default: ../shared/data beside the repository, configured as DSH_SHARED_DATA_DIR)";
}

}  // namespace dsh_test

// A macro, not a function: GTEST_SKIP / GTEST_FAIL return from the calling test body or SetUp.
#define DSH_REQUIRE_SHARED_DATA(sub)                                                               \
  do {                                                                                             \
    const std::string dsh_missing_ = dsh_test::shared_data_missing(sub);                           \
    if (!dsh_missing_.empty()) {                                                                   \
      if (dsh_test::ci_is_true()) GTEST_FAIL() << dsh_missing_ << " (CI=true: a failure, not a skip)"; \
      GTEST_SKIP() << dsh_missing_;                                                                \
    }                                                                                              \
  } while (0)
