#include "biscale/core/brdf_error.hpp"

#include <cmath>
#include <limits>

#include "biscale/core/check.hpp"

namespace biscale {

double relative_brdf_error(const BrdfSamples& target, const BrdfSamples& approx, const AngularDomain& domain) {
  BISCALE_CHECK_EQ(std::size_t(target.rows()), domain.pair_count());
  BISCALE_CHECK_EQ(target.rows(), approx.rows());
  const std::size_t ni = domain.incident.size();
  double diff = 0.0, norm = 0.0;
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o) {
    double diff_o = 0.0, norm_o = 0.0;
    for (std::size_t i = 0; i < ni; ++i) {
      const std::size_t p = domain.pair_index(i, o);
      const double w = domain.incident.weights[i];
      diff_o += w * (target.row(p) - approx.row(p)).square().sum();
      norm_o += w * target.row(p).square().sum();
    }
    diff += domain.outgoing.weights[o] * diff_o;
    norm += domain.outgoing.weights[o] * norm_o;
  }
  if (norm == 0.0) return diff == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
  return std::sqrt(diff / norm);
}

}  // namespace biscale
