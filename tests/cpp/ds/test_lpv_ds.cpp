#include <gtest/gtest.h>
TEST(Placeholder, LpvDs) { GTEST_FAIL() << "not written yet"; }
