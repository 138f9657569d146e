#pragma once
// The BRDF of any continuous ink combination (paper Sec. 5): c is
// reconstructed from its K nearest measured combinations in ink space with
// locally linear weights (sum w_k = 1, regularized), c ~ sum w_k c_k, and its
// BRDF is the same combination of theirs, rho_c = sum w_k rho_{c_k}; in the
// basis, W_c = sum w_k W_{c_k}, projected onto the valid weights (w >= 0,
// sum <= 1) in the BRDF metric.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

namespace biscale::gamut {

struct InterpolationOptions {
  int neighbours = 5;            ///< K
  double regularization = 1e-3;  ///< of the local Gram matrix, relative to its trace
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

 private:
  struct Index;
  std::shared_ptr<const Index> index_;  // immutable, shared by copies
  InterpolationOptions options_;
};

}  // namespace biscale::gamut
