#include "biscale/capture/linear_light.hpp"

#include "biscale/core/error.hpp"

namespace biscale::capture {
namespace detail {

const std::vector<std::pair<double, double>>& gauss_legendre(int n) {
  constexpr int kMax = 64;
  static const std::array<std::vector<std::pair<double, double>>, kMax + 1> tables = [] {
    std::array<std::vector<std::pair<double, double>>, kMax + 1> t;
    for (int m = 1; m <= kMax; ++m)
      for (int i = 0; i < m; ++i) {
        // Newton's method on P_m from the Chebyshev guess.
        double x = std::cos(kPi * (i + 0.75) / (m + 0.5)), dp = 0.0;
        for (int it = 0; it < 100; ++it) {
          double p0 = 1.0, p1 = x;
          for (int k = 2; k <= m; ++k) {
            const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
            p0 = p1;
            p1 = p2;
          }
          dp = m * (x * p1 - p0) / (x * x - 1.0);
          const double dx = p1 / dp;
          x -= dx;
          if (std::abs(dx) < 1e-15) break;
        }
        const double w = 2.0 / ((1.0 - x * x) * dp * dp);
        t[m].emplace_back(0.5 * (1.0 - x), 0.5 * w);  // mapped to [0, 1]
      }
    return t;
  }();
  if (n < 1 || n > kMax) throw Error("quadrature: 1.." + std::to_string(kMax) + " nodes per side");
  return tables[n];
}

}  // namespace detail

}  // namespace biscale::capture
