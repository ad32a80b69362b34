#pragma once
// expect_error(fn, {pieces}): fn must throw E (std::invalid_argument by default) whose message
// contains every piece; shared by the tests that check the wording of bad-input errors.
#include <gtest/gtest.h>

#include <functional>
#include <initializer_list>
#include <stdexcept>
#include <string>

template <typename E = std::invalid_argument>
void expect_error(const std::function<void()>& fn, std::initializer_list<std::string> pieces) {
  try {
    fn();
    ADD_FAILURE() << "no exception thrown; expected one containing '" << *pieces.begin() << "'";
  } catch (const E& e) {
    const std::string what = e.what();
    for (const auto& piece : pieces)
      EXPECT_NE(what.find(piece), std::string::npos) << "message lacks '" << piece << "':\n  " << what;
  }
}
