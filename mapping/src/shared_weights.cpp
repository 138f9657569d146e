#include "biscale/mapping/shared_weights.hpp"

#include <tbb/parallel_for.h>

#include <string>

#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "facet_terms.hpp"

namespace biscale::mapping {

PairClasses PairClasses::identity(const AngularDomain& domain) {
  PairClasses c;
  const std::size_t n = domain.pair_count(), ni = domain.incident.size();
  c.of_pair.resize(n);
  c.sample_pair.resize(n);
  c.weight.resize(Eigen::Index(n));
  for (std::size_t p = 0; p < n; ++p) {
    c.of_pair[p] = c.sample_pair[p] = std::uint32_t(p);
    c.weight[Eigen::Index(p)] = domain.pair_weight(p % ni, p / ni);
  }
  return c;
}

PairClasses PairClasses::isotropic(const ThetaPhiGrid& grid) {
  grid.validate("isotropic pair classes");
  const AngularDomain domain = AngularDomain::from_grid(grid);
  const int nt = grid.n_theta, np = grid.n_phi, folds = np / 2 + 1;
  const std::size_t ni = domain.incident.size();
  PairClasses c;
  c.of_pair.resize(domain.pair_count());
  c.sample_pair.assign(std::size_t(nt * nt * folds), std::uint32_t(-1));
  c.weight = Eigen::VectorXd::Zero(Eigen::Index(c.sample_pair.size()));
  for (std::size_t p = 0; p < domain.pair_count(); ++p) {
    const int i = int(p % ni), o = int(p / ni);
    const int d = ((o % np) - (i % np) + np) % np;
    const std::size_t k = std::size_t(((o / np) * nt + i / np) * folds + std::min(d, np - d));
    c.of_pair[p] = std::uint32_t(k);
    if (c.sample_pair[k] == std::uint32_t(-1)) c.sample_pair[k] = std::uint32_t(p);
    c.weight[Eigen::Index(k)] += domain.pair_weight(std::size_t(i), std::size_t(o));
  }
  return c;
}

namespace {

// The Gram does not depend on the target.
Eigen::MatrixXd gram_of(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                        std::span<const CookTorrance> basis, const PairClasses& classes) {
  if (basis.empty()) throw Error("shared weights: the ink basis is empty");
  if (classes.of_pair.size() != domain.pair_count())
    throw Error("shared weights: pair classes of " + std::to_string(classes.of_pair.size()) +
                " pairs for a domain of " + std::to_string(domain.pair_count()));
  return weight_normal_equations(field, visibility, domain, basis,
                                 BrdfSamples::Zero(Eigen::Index(domain.pair_count()), 3))
      .gram;
}

}  // namespace

SharedWeightDesign::SharedWeightDesign(const HeightField& field, const FacetVisibility& visibility,
                                       const AngularDomain& domain, std::span<const CookTorrance> basis,
                                       PairClasses classes)
    : classes_(std::move(classes)), gram_(gram_of(field, visibility, domain, basis, classes_)) {
  sum_classes(field, visibility, domain, basis);
}

void SharedWeightDesign::rebuild(const HeightField& field, const FacetVisibility& visibility,
                                 const AngularDomain& domain, std::span<const CookTorrance> basis,
                                 PairClasses classes) {
  classes_ = std::move(classes);
  gram_ = SharedGram(gram_of(field, visibility, domain, basis, classes_));
  sum_classes(field, visibility, domain, basis);
}

void SharedWeightDesign::sum_classes(const HeightField& field, const FacetVisibility& visibility,
                                     const AngularDomain& domain, std::span<const CookTorrance> basis) {
  const Eigen::Index facets = field.facet_count(), terms = Eigen::Index(basis.size());
  kd_.resize(3, terms);
  ks_.resize(3, terms);
  for (Eigen::Index m = 0; m < terms; ++m) {
    kd_.col(m) = basis[std::size_t(m)].kd.matrix() * kInvPi;
    ks_.col(m) = basis[std::size_t(m)].ks.matrix();
  }
  // Class sums of the rows of facet_weights.cpp's u and v, times sqrt(w) once
  // more (the target's row weight). Each facet owns its columns, and its
  // pairs are summed in pair order: the same sums on any threads.
  const std::vector<double> area = projected_area(field, visibility, domain);
  const Eigen::VectorXd w = detail::pair_weights(domain);
  u_.setZero(Eigen::Index(classes_.count()), facets);
  v_.setZero(Eigen::Index(classes_.count()), facets * terms);
  tbb::parallel_for(Eigen::Index(0), facets, [&](Eigen::Index f) {
    detail::PairGeometryBlock pairs;
    std::vector<Eigen::Index> class_of;
    detail::visit_facet_pairs(field, visibility, domain, int(f), [&](const detail::FacetPair& t) {
      class_of.push_back(classes_.of_pair[t.pair]);
      pairs.add(t, w[Eigen::Index(t.pair)] * t.scale / area[t.o]);
    });
    const Eigen::ArrayXXd sigma = pairs.specular_factors(basis);
    for (std::size_t k = 0; k < class_of.size(); ++k) {
      const double t = pairs.weight(k);
      u_(class_of[k], f) += t;
      for (Eigen::Index m = 0; m < terms; ++m) v_(class_of[k], f * terms + m) += t * sigma(Eigen::Index(k), m);
    }
  });
}

WeightNormalEquations SharedWeightDesign::equations(const BrdfSamples& class_target) const {
  if (class_target.rows() != Eigen::Index(classes_.count()))
    throw Error("shared weights: a target of " + std::to_string(class_target.rows()) + " samples for " +
                std::to_string(classes_.count()) + " pair classes");
  const Eigen::Index terms = kd_.cols(), facets = u_.cols();
  const Eigen::MatrixXd yd = class_target.matrix() * kd_, ys = class_target.matrix() * ks_;
  WeightNormalEquations out;
  out.gram = gram_.gram();
  out.rhs.resize(facets * terms);
  const Eigen::MatrixXd ud = u_.transpose() * yd;  // facets x terms
  for (Eigen::Index f = 0; f < facets; ++f)
    for (Eigen::Index m = 0; m < terms; ++m) out.rhs[f * terms + m] = ud(f, m) + v_.col(f * terms + m).dot(ys.col(m));
  out.norm2 = classes_.weight.dot(class_target.matrix().rowwise().squaredNorm());
  return out;
}

std::size_t SharedWeightDesign::bytes_for(std::size_t classes, int facets, int terms) {
  const std::size_t n = std::size_t(facets) * std::size_t(terms);
  return sizeof(double) * (classes * (std::size_t(facets) + n + 1) + n * n) + SharedGram::bytes_for(Eigen::Index(n)) +
         sizeof(std::uint32_t) * classes;
}

std::size_t SharedWeightDesign::bytes() const {
  return bytes_for(classes_.count(), int(u_.cols()), terms()) + sizeof(std::uint32_t) * classes_.of_pair.size();
}

SharedRefit refit_weights(const SharedWeightDesign& design, const WeightNormalEquations& equations,
                          const Eigen::VectorXd& start, double tolerance, int admm_iterations) {
  IterativeWeightsOptions options;
  options.tolerance = tolerance;
  options.start = start;
  SharedRefit out;
  out.weights = design.shared_gram().bounded_weights(equations.rhs, design.terms(), options, admm_iterations);
  out.error = weights_error(equations, out.weights);
  return out;
}

}  // namespace biscale::mapping
