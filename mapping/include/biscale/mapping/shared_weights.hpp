#pragma once
// Weights-only refits on shared heights (paper Sec. 4.1, "Subsampling"):
// with the heights fixed, a patch's effective BRDF is linear in its facet
// weights (Eq. 6), so the weights step's Gram depends on the heights and the
// basis alone and every BRDF mapped onto the same heights shares it. A BRDF
// then needs only its own right-hand side, a sum over the domain's pairs of
// the design's rows times its samples, and a bounded solve.
//
// That sum is shortened exactly by the target's own structure: a target that
// is constant on classes of pairs needs only the design's class sums. An
// isotropic BRDF on a (theta, phi) grid depends on (theta_i, theta_o,
// |phi_o - phi_i|) alone: 10 x 10 x 21 classes on the paper's 160,000 pairs.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/brdf_models.hpp"
#include "biscale/core/nnls.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {

/// A partition of a domain's pairs (p = o Ni + i) into classes on which the
/// targets of interest are constant.
struct PairClasses {
  std::vector<std::uint32_t> of_pair;      ///< the class of every pair
  std::vector<std::uint32_t> sample_pair;  ///< one pair of each class, where targets are sampled
  Eigen::VectorXd weight;                  ///< each class's summed pair weights

  /// Every pair its own class: any target.
  static PairClasses identity(const AngularDomain& domain);
  /// The classes of isotropic BRDFs on AngularDomain::from_grid(grid): equal
  /// theta rows and equal |phi_o - phi_i| (folded to [0, pi]).
  static PairClasses isotropic(const ThetaPhiGrid& grid);
  std::size_t count() const { return sample_pair.size(); }
};

/// A target sampled (cosine-weighted) at the classes' sample pairs.
template <typename CosineWeighted>
BrdfSamples sample_classes(const CosineWeighted& brdf, const AngularDomain& domain, const PairClasses& classes) {
  BrdfSamples out(Eigen::Index(classes.count()), 3);
  const std::size_t ni = domain.incident.size();
  for (std::size_t k = 0; k < classes.count(); ++k) {
    const std::size_t p = classes.sample_pair[k];
    out.row(Eigen::Index(k)) = brdf.eval_cosine(domain.incident.directions[p % ni], domain.outgoing.directions[p / ni]);
  }
  return out;
}

/// The weights step of one height field, shared by every target constant on
/// `classes`: the Gram (weight_normal_equations') and the design's class sums.
class SharedWeightDesign {
 public:
  /// `visibility` for `field` on `domain`; throws biscale::Error when the
  /// classes or the visibility do not belong to the domain.
  SharedWeightDesign(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                     std::span<const CookTorrance> basis, PairClasses classes);
  /// Another height field's design, as the constructor's, in this one's
  /// memory where the sizes agree: a design of every pair holds hundreds of
  /// MB, whose fresh pages can cost more to touch than to fill.
  void rebuild(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
               std::span<const CookTorrance> basis, PairClasses classes);

  /// The normal equations of a target given on the classes (sample_classes):
  /// exactly weight_normal_equations' for the same target on the whole domain.
  WeightNormalEquations equations(const BrdfSamples& class_target) const;

  const Eigen::MatrixXd& gram() const { return gram_.gram(); }
  /// The Gram with what every bounded solve on it shares (its largest
  /// eigenvalue, ADMM's factored step).
  const SharedGram& shared_gram() const { return gram_; }
  const PairClasses& classes() const { return classes_; }
  int terms() const { return int(kd_.cols()); }
  /// Bytes held, for memory estimates.
  std::size_t bytes() const;
  /// What a design with `classes` classes, `facets` facets and `terms` terms holds.
  static std::size_t bytes_for(std::size_t classes, int facets, int terms);

 private:
  // The class sums, into u_ and v_ (resized, their memory kept where it fits).
  void sum_classes(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                   std::span<const CookTorrance> basis);

  PairClasses classes_;
  SharedGram gram_;
  Eigen::MatrixXd u_;         // classes x facets: class sums of sqrt(w) t_f (facet_weights.cpp's u)
  Eigen::MatrixXd v_;         // classes x facets * terms: the same times sigma_m
  Eigen::Matrix3Xd kd_, ks_;  // per term, kd / pi and ks
};

/// A target's weights on shared heights.
struct SharedRefit {
  Eigen::VectorXd weights;  ///< facet f, term m at f * terms + m
  double error = 0.0;       ///< core relative error on the design's domain
};

/// The bounded weights of `equations` (from `design`), from `start` (e.g. the
/// representative's weights) by the design's SharedGram::bounded_weights:
/// `admm_iterations` of ADMM, then FISTA to `tolerance`.
SharedRefit refit_weights(const SharedWeightDesign& design, const WeightNormalEquations& equations,
                          const Eigen::VectorXd& start, double tolerance, int admm_iterations = kAdmmIterations);

}  // namespace biscale::mapping
