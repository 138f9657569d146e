#include "biscale/mapping/facet_weights.hpp"

#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"

namespace biscale::mapping {

FacetWeights solve_facet_weights(const Eigen::MatrixXd& design, int terms, const BrdfSamples& target,
                                 const AngularDomain& domain) {
  const Eigen::Index rows = 3 * Eigen::Index(domain.pair_count());
  if (design.rows() != rows || target.rows() != Eigen::Index(domain.pair_count()) || terms < 1 ||
      design.cols() % terms != 0)
    throw Error("facet weights: the design (" + std::to_string(design.rows()) + " x " + std::to_string(design.cols()) +
                "), target and domain do not match");
  // The metric's quadrature weights per row (pair weight, for its 3 channels).
  Eigen::VectorXd d(rows);
  const std::size_t ni = domain.incident.size();
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o)
    for (std::size_t i = 0; i < ni; ++i)
      d.segment<3>(3 * Eigen::Index(o * ni + i)).setConstant(domain.pair_weight(i, o));
  const Eigen::Map<const Eigen::VectorXd> y(target.data(), rows);
  // Normal equations by one symmetric rank update of the weighted design
  // (the design is large: 3 pairs x facets terms).
  const Eigen::MatrixXd scaled = d.cwiseSqrt().asDiagonal() * design;
  Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(design.cols(), design.cols());
  gram.selfadjointView<Eigen::Lower>().rankUpdate(scaled.transpose());
  gram = gram.selfadjointView<Eigen::Lower>();
  FacetWeights out;
  out.weights = bounded_weights(gram, scaled.transpose() * (d.cwiseSqrt().asDiagonal() * y), terms);
  const Eigen::VectorXd fit = design * out.weights;
  const BrdfSamples fitted = Eigen::Map<const BrdfSamples>(fit.data(), target.rows(), 3);
  out.error = relative_brdf_error(target, fitted, domain);
  return out;
}

}  // namespace biscale::mapping
