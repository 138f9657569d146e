#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "biscale/core/check.hpp"
#include "biscale/core/vector_exp.hpp"

namespace biscale {
namespace {

// Units in the last place between two doubles of the same sign.
double ulps(double a, double b) {
  if (a == b) return 0.0;
  return std::abs(a - b) / (std::nextafter(std::max(a, b), std::numeric_limits<double>::infinity()) - std::max(a, b));
}

// Against std::exp (each is within about an ulp of the exact value, so the
// two within two of each other) over the range the Beckmann lobes use (large negative
// arguments, which underflow, included) and a little beyond, on every
// length up to a few vectors, so that each remainder is covered.
TEST(VectorExp, MatchesStdExpToTwoUlpsOnEveryLength) {
  for (std::size_t n = 0; n <= 13; ++n) {
    std::vector<double> x(n), out(n, -1.0);
    for (std::size_t k = 0; k < n; ++k) x[k] = -800.0 + 900.0 * double(k) / 13.0 + 0.37 * double(k % 3);
    exp_of_scaled(x, 1.0, out);
    for (std::size_t k = 0; k < n; ++k) {
      const double want = std::exp(x[k]);
      if (want < std::numeric_limits<double>::min())
        EXPECT_LE(std::abs(out[k] - want), std::numeric_limits<double>::min()) << "x = " << x[k];
      else
        EXPECT_LE(ulps(out[k], want), 2.0) << "x = " << x[k] << ": " << out[k] << " against " << want;
    }
  }
  std::vector<double> x, out;
  for (double v = -60.0; v <= 5.0; v += 0.0137) x.push_back(v);
  out.resize(x.size());
  exp_of_scaled(x, -2.5, out);
  double worst = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) worst = std::max(worst, ulps(out[k], std::exp(-2.5 * x[k])));
  EXPECT_LE(worst, 2.0);
}

// A value's exp does not depend on where it lies in the array, or on its
// neighbours: the same bits at every position and in place.
TEST(VectorExp, SameBitsAtAnyPositionAndInPlace) {
  const double v = -3.718281828;
  std::vector<double> want(1);
  exp_of_scaled(std::vector<double>{v}, 0.75, want);
  for (std::size_t n = 1; n <= 9; ++n)
    for (std::size_t at = 0; at < n; ++at) {
      std::vector<double> x(n, 1.0 + double(n)), out(n);
      x[at] = v;
      exp_of_scaled(x, 0.75, out);
      EXPECT_EQ(out[at], want[0]) << "length " << n << ", position " << at;
      exp_of_scaled(x, 0.75, x);
      EXPECT_EQ(x[at], want[0]) << "in place, length " << n << ", position " << at;
    }
}

TEST(VectorExp, SizeMismatchIsAnInternalError) {
  std::vector<double> x(5), out(4);
  EXPECT_THROW(exp_of_scaled(x, 1.0, out), InternalError);
}

}  // namespace
}  // namespace biscale
