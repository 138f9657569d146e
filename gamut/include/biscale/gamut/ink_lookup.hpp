#pragma once
// The lookup from desired basis weights to a printable ink combination
// (paper Sec. 3): the printable ink space sampled densely, each sample's
// weights by the K = 5 interpolation, all indexed with FLANN in a space where
// Euclidean distance is the BRDF metric's, ||sum (w - v)_m rho_m||, so the
// nearest entry is the printable BRDF closest to the desired one.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace biscale::gamut {

struct InkMatch {
  int entry = 0;
  std::vector<std::uint8_t> ink;  ///< ink values 0..255 per channel
  Eigen::VectorXd weights;        ///< its basis weights
  /// The core relative error of the printable BRDF against the desired one
  /// (on the basis fit's domain); 0 for an exact hit.
  double error = 0.0;
};

class InkLookup {
 public:
  /// `inks`: entries x channels; `weights`: entries x terms; `gram`: the
  /// basis' metric (basis_gram).
  InkLookup(std::vector<std::vector<std::uint8_t>> inks, Eigen::MatrixXd weights, const Eigen::MatrixXd& gram);

  /// The printable combination nearest to `desired` weights. Requests outside
  /// the gamut (weights of no printable combination) go to the nearest
  /// printable point, with its error.
  InkMatch query(const Eigen::VectorXd& desired) const;
  /// The `count` printable combinations nearest to `desired`, nearest first
  /// (fewer when the table is smaller).
  std::vector<InkMatch> nearest(const Eigen::VectorXd& desired, int count) const;
  /// The entries of nearest(desired, count), nearest first.
  std::vector<int> nearest_entries(const Eigen::VectorXd& desired, int count) const;

  std::size_t size() const;

 private:
  InkMatch match(int entry, const Eigen::VectorXd& desired) const;
  struct Index;
  std::shared_ptr<const Index> index_;
};

}  // namespace biscale::gamut
