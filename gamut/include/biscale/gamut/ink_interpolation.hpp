#pragma once
// The BRDF of any continuous ink combination (paper Sec. 5): c is
// reconstructed from its K nearest measured combinations in ink space with
// locally linear weights (sum w_k = 1, regularized), c ~ sum w_k c_k, and its
// BRDF is the same combination of theirs, rho_c = sum w_k rho_{c_k}; in the
// basis, W_c = sum w_k W_{c_k}, projected onto the valid weights (w >= 0,
// sum <= 1) in the BRDF metric.
//
// Dot gain and absorption bend the ink response between a chart's levels, so
// by default the weights are taken in linearised ink coordinates: each
// channel through a tone curve estimated from the measurements themselves
// (ToneCurve), in which equal steps change the BRDF by equal amounts. The
// K nearest are still found by ink value: on a chart's grid they are the
// request's cell and its neighbours in every channel, which a linearised
// channel with very unequal steps would crowd out.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace biscale::gamut {

/// The coordinates in which the K neighbours' weights are taken.
enum class InkSpace {
  coverage,  ///< the ink values themselves (0..1), as the paper
  tone,      ///< every channel through its tone curve
};

/// "coverage" or "tone", as in options and files.
std::string to_string(InkSpace space);
/// Throws biscale::Error naming `where` for any other name.
InkSpace ink_space_from_string(const std::string& name, const std::string& where);

/// One ink channel's tone curve: a monotone map of its coverage onto [0, 1]
/// through knots at the measured levels, whose step between two consecutive
/// levels is proportional to how far the BRDF moves (in the basis metric)
/// when only that channel changes between them, averaged over every measured
/// pair of combinations that differ so; between knots a monotone cubic
/// (Fritsch-Carlson), so that the curve follows the response's bend inside
/// a level step too.
class ToneCurve {
 public:
  /// The identity.
  ToneCurve();
  /// `coverage` increasing from 0 to 1, `linearised` increasing from 0 to 1,
  /// of the same size (at least 2); throws biscale::Error otherwise.
  ToneCurve(std::vector<double> coverage, std::vector<double> linearised);
  /// The curve at any coverage (clamped to [0, 1]).
  double operator()(double c) const;
  const std::vector<double>& coverage() const { return coverage_; }
  const std::vector<double>& linearised() const { return linearised_; }

 private:
  std::vector<double> coverage_, linearised_, slopes_;  // slopes_: the cubic's at the knots
};

/// One tone curve per channel of `inks` (combinations x channels, in [0, 1])
/// with basis weights `weights` under the metric `gram`. A channel with one
/// measured level, or without a pair of combinations differing in it alone,
/// keeps the identity; an interval without such a pair takes the mean slope
/// of the others, and every interval's slope is at least a small fraction of
/// the mean, so that distinct inks keep distinct coordinates.
std::vector<ToneCurve> estimate_tone_curves(const Eigen::MatrixXd& inks, const Eigen::MatrixXd& weights,
                                            const Eigen::MatrixXd& gram);

struct InterpolationOptions {
  int neighbours = 5;            ///< K
  double regularization = 1e-3;  ///< of the local Gram matrix, relative to its trace
  InkSpace space = InkSpace::tone;
  /// Throws biscale::Error naming the field that is out of range.
  void validate() const;
};

struct InterpolatedWeights {
  Eigen::VectorXd weights;           ///< basis weights W_c
  std::vector<int> neighbours;       ///< measured combinations used
  std::vector<double> coefficients;  ///< their w_k (sum 1)
};

class InkInterpolation {
 public:
  /// `inks`: measured combinations x channels, in [0, 1] (ink coverage);
  /// `weights`: their basis weights (combinations x terms); `gram`: the
  /// basis' metric (basis_gram), for the projection.
  InkInterpolation(Eigen::MatrixXd inks, Eigen::MatrixXd weights, Eigen::MatrixXd gram,
                   const InterpolationOptions& options);

  /// W_c of combination `ink` (channels values in [0, 1]). `exclude` leaves
  /// one measured combination out (leave-one-out validation).
  InterpolatedWeights interpolate(const Eigen::VectorXd& ink, std::optional<int> exclude = std::nullopt) const;

  const InterpolationOptions& options() const { return options_; }
  Eigen::Index channels() const;
  /// Per channel; the identity in InkSpace::coverage.
  const std::vector<ToneCurve>& tone_curves() const;

 private:
  struct Index;
  std::shared_ptr<const Index> index_;  // immutable, shared by copies
  InterpolationOptions options_;
};

}  // namespace biscale::gamut
