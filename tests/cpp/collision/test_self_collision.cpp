#include <gtest/gtest.h>
TEST(Placeholder, SelfCollision) { GTEST_FAIL() << "not written yet"; }
