#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <type_traits>

#include "biscale/core/check.hpp"

namespace biscale {
namespace {

std::string failure_of(void (*f)()) {
  try {
    f();
  } catch (const InternalError& e) {
    return e.what();
  }
  return "no failure";
}

TEST(Check, PassingChecksDoNothingAndFailingOnesPrintBothValues) {
  EXPECT_EQ(failure_of([] {
              BISCALE_CHECK(1 + 1 == 2);
              BISCALE_CHECK_EQ(3, 3);
              BISCALE_CHECK_LT(2.0, 3.0);
              BISCALE_CHECK_GE(3, 3);
            }),
            "no failure");
  const std::string eq = failure_of([] {
    const int rows = 4;
    BISCALE_CHECK_EQ(rows, 5);
  });
  EXPECT_NE(eq.find("test_check.cpp:"), std::string::npos) << eq;
  EXPECT_NE(eq.find("rows == 5 (4 vs 5)"), std::string::npos) << eq;
  const std::string lt = failure_of([] { BISCALE_CHECK_LT(0.5, 0.25); });
  EXPECT_NE(lt.find("0.5 < 0.25 (0.5 vs 0.25)"), std::string::npos) << lt;
  const std::string plain = failure_of([] { BISCALE_CHECK(false && "never"); });
  EXPECT_NE(plain.find("false && \"never\""), std::string::npos) << plain;
}

// A failed check is a bug, not a user's mistake: the CLI reports it as an
// internal error, so it must not be a biscale::Error.
TEST(Check, FailuresAreInternalErrorsNotUserErrors) {
  static_assert(!std::is_base_of_v<std::runtime_error, InternalError>);
  EXPECT_THROW(BISCALE_CHECK_NE(1, 1), InternalError);
}

}  // namespace
}  // namespace biscale
