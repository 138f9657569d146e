#pragma once
// BRDF mapping's height parameterization and height step (Sec. 4.1): the
// periodic free heights, the manufacturing limits, and the objective that
// L-BFGS minimizes over the heights with the BFVF and weights held fixed.
#include <ceres/ceres.h>

#include <random>
#include <span>
#include <vector>

#include "biscale/core/angular_domain.hpp"
#include "biscale/core/brdf_models.hpp"
#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/height_field.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping::detail {

/// The periodic height parameterization: u(i, j), 0 <= i, j < N_h, with
/// u(0, 0) = 0 fixed and vertex (a, b) at u(a mod N_h, b mod N_h), raised by
/// `ramp` on the far edges (a = N_h, b = N_h); the free heights are u in the
/// order j N_h + i, from 1. The ramp is the patch's tilt, not a variable.
/// The field has the grid and cell diagonals of `cells`.
HeightField field_from(const HeightField& cells, std::span<const double> free_heights, const Ramp& ramp = {});
std::vector<double> free_heights_of(const HeightField& field);

/// The field's relief scaled about its mean just enough to meet both limits
/// (the ramp kept).
HeightField within_limits(const HeightField& field, const ManufacturingLimits& limits);

/// Whether every facet of `cells` (row-major cells, each with its two
/// facets) is within the slope limit.
bool cells_within_slope_limit(const HeightField& field, std::span<const std::size_t> cells,
                              const ManufacturingLimits& limits);

/// A smooth penalty on limit violations, which keeps L-BFGS near the
/// feasible set (within_limits then enforces the limits exactly). With
/// `d_heights` (one per vertex height, as HeightField::heights(); the ramp
/// held fixed), its gradient is added there.
double limit_penalty(const HeightField& field, const ManufacturingLimits& limits, std::span<double> d_heights = {});

/// The height step's objective: the squared relative error of Eq. 2 with the
/// BFVF and facet weights fixed, plus the limit penalty, as a function of the
/// free heights. The gradient is analytic: the error moves with each facet's
/// normal and area only, and those with its three vertex heights.
class HeightStep final : public ceres::FirstOrderFunction {
 public:
  /// Over fields with the grid and cell diagonals of `cells`.
  HeightStep(const HeightField& cells, const Ramp& ramp, const ManufacturingLimits& limits,
             const FacetVisibility& vis, const AngularDomain& domain, std::span<const CookTorrance> basis,
             const Eigen::MatrixXd& weights, const BrdfSamples& target);

  int NumParameters() const override { return cells_.n() * cells_.n() - 1; }
  bool Evaluate(const double* x, double* cost, double* gradient) const override;

  /// The objective at `field` (any heights of the geometry's grid, periodic
  /// or not: whole-surface mapping moves a patch's edges); with `d_heights`
  /// (zeros, one per vertex height, as HeightField::heights()), its gradient
  /// is added there.
  double evaluate(const HeightField& field, std::span<double> d_heights = {}) const;

  /// Holds every facet that touches none of `moving` (vertex indices, as
  /// HeightField::heights()) at its terms in `field`: evaluate() then
  /// recomputes only the others, for fields that differ from `field` at
  /// `moving` alone, and its gradient is exact at those vertices only.
  void hold_facets(const HeightField& field, std::span<const std::size_t> moving);

 private:
  // Facet f's mixture on the terms it weights: a term of zero weight adds
  // nothing to Eq. 2 nor to its gradient, and a fitted facet weights few of
  // the basis's terms.
  struct FacetMixture {
    std::vector<CookTorrance> lobes;  // the weighted terms
    Eigen::MatrixX3d specular;        // w_m ks_m (weighted terms x RGB)
    Eigen::VectorXd two_over_a2;      // 2 / alpha_m^2
    Eigen::Vector3d diffuse;          // sum_m w_m kd_m / pi
  };

  // One facet's visible pairs with both cosines positive, their BFVF
  // fractions gamma / A_f, each weighted term's (n.wi)(n.wo) sigma_m (pairs x
  // weighted terms), the facet's projected mixture (pairs x RGB), and its share of
  // A(wo): Eq. 2's terms before the division by A(wo), evaluated once per
  // evaluation for the value and the gradient.
  struct FacetLobes {
    std::vector<std::uint32_t> pair;
    std::vector<double> fraction, ci, co;  // ci, co: n.wi, n.wo
    Eigen::ArrayXXd q;
    Eigen::ArrayX3d value;
    std::vector<double> area;
  };

  FacetLobes facet_lobes(const HeightField& field, int f) const;
  double loss(const BrdfSamples& sum, const std::vector<double>& area, BrdfSamples* d_sum = nullptr,
              std::vector<double>* d_area = nullptr) const;

  HeightField cells_;
  Ramp ramp_;
  ManufacturingLimits limits_;
  const FacetVisibility& vis_;
  const AngularDomain& domain_;
  const BrdfSamples& target_;
  Eigen::VectorXd pair_weight_;
  double norm2_ = 1.0;
  std::vector<FacetMixture> mixture_;  // per facet
  std::vector<char> held_;             // per facet, when hold_facets was called
  BrdfSamples held_sum_;               // the held facets' sums S_p and areas A(wo)
  std::vector<double> held_area_;
  std::vector<double> inv_sum_length_;  // 1 / |wi + wo| of each pair
};

/// A height step's directions: per theta row of the error grid, `per_row` of
/// its phi columns, one drawn in each of `per_row` equal phi strata,
/// incident and outgoing drawn independently; `incident` and `outgoing`
/// index the error grid's.
struct StepDirections {
  AngularDomain domain;
  std::vector<std::size_t> incident, outgoing;
};
StepDirections draw_step_directions(const ThetaPhiGrid& grid, const AngularDomain& error, int per_row,
                                    std::mt19937_64& rng);

/// The same, with the target's samples there.
struct StepDomain {
  AngularDomain domain;
  BrdfSamples target;
};
StepDomain draw_step_domain(const ThetaPhiGrid& grid, const AngularDomain& error, const BrdfSamples& target,
                            int per_row, std::mt19937_64& rng);

/// L-BFGS (Nocedal 1980) on a smooth objective of few variables, as Ceres
/// runs it, silently, with Ceres's default tolerances.
ceres::GradientProblemSolver::Options lbfgs_options(int iterations);

/// The height step's minimizer: Ceres's L-BFGS (Nocedal 1980), silent, with
/// tighter tolerances than its defaults, as the relative error changes little
/// per step near a fit. Takes ownership of `objective`.
void minimize_heights(ceres::FirstOrderFunction* objective, std::vector<double>& x, int iterations);

}  // namespace biscale::mapping::detail
