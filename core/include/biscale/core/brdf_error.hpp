#pragma once
// The one BRDF error metric of biscale: the relative error of Ngan et al.
// 2005 with the cosine factor, as paper Eq. 9 and Table 1 use it,
//
//   E(target, approx) = sqrt( sum_p w_p |f_t(p) - f_a(p)|^2 / sum_p w_p |f_t(p)|^2 )
//
// over the pairs p = (wi, wo) of an AngularDomain with quadrature weights
// w_p = dw_i dw_o, where f = rho(wi, wo) cos(theta_i) (cosine in the BRDF's
// own frame) and |.|^2 sums the three RGB channels. Properties: E = 0 for
// identical BRDFs; E(rho, s rho) = |1 - s|; E(s a, s b) = E(a, b); E is not
// symmetric (it is relative to the target).
#include <Eigen/Core>
#include <cstddef>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf.hpp"

namespace biscale {

/// f(wi, wo) = rho cos(theta_i) at every pair; row p = o * Ni + i.
using BrdfSamples = Eigen::Array<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// Samples anything with eval_cosine(wi, wo) (Brdf, RotatedBrdf, ...).
template <typename CosineWeighted>
BrdfSamples sample_brdf(const CosineWeighted& brdf, const AngularDomain& domain) {
  const std::size_t ni = domain.incident.size();
  BrdfSamples s(domain.pair_count(), 3);
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i)
      s.row(domain.pair_index(i, o)) =
          brdf.eval_cosine(domain.incident.directions[i], domain.outgoing.directions[o]).transpose();
  return s;
}

/// The relative error of `approx` against `target`, both sampled on `domain`.
/// A target with zero norm gives +infinity unless approx is zero too (0).
double relative_brdf_error(const BrdfSamples& target, const BrdfSamples& approx, const AngularDomain& domain);

/// Convenience: samples both on `domain` and compares.
template <typename A, typename B>
double relative_brdf_error(const A& target, const B& approx, const AngularDomain& domain) {
  return relative_brdf_error(sample_brdf(target, domain), sample_brdf(approx, domain), domain);
}

}  // namespace biscale
