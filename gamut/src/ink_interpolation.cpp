#include "biscale/gamut/ink_interpolation.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <flann/flann.hpp>

#include "biscale/core/check.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"

namespace biscale::gamut {

struct InkInterpolation::Index {
  Eigen::MatrixXd inks, weights, gram;
  std::vector<double> points;  // row-major copy that FLANN indexes in place
  std::unique_ptr<flann::Index<flann::L2<double>>> tree;
};

void InterpolationOptions::validate() const {
  if (neighbours < 1 || neighbours > 64)
    throw Error("ink interpolation options: neighbours must be 1 to 64, not " + std::to_string(neighbours));
  if (!(regularization > 0.0 && std::isfinite(regularization)))
    throw Error("ink interpolation options: regularization must be positive and finite, not " +
                std::to_string(regularization));
}

InkInterpolation::InkInterpolation(Eigen::MatrixXd inks, Eigen::MatrixXd weights, Eigen::MatrixXd gram,
                                   const InterpolationOptions& options)
    : options_(options) {
  options.validate();
  if (inks.rows() != weights.rows() || inks.rows() == 0)
    throw Error("ink interpolation: " + std::to_string(inks.rows()) + " combinations with " +
                std::to_string(weights.rows()) + " weight vectors");
  if (options.neighbours < 1 || options.neighbours > inks.rows())
    throw Error("ink interpolation: " + std::to_string(options.neighbours) + " neighbours from " +
                std::to_string(inks.rows()) + " measured combinations");
  auto index = std::make_shared<Index>();
  index->inks = std::move(inks);
  index->weights = std::move(weights);
  index->gram = std::move(gram);
  const Eigen::Index n = index->inks.rows(), ch = index->inks.cols();
  index->points.resize(std::size_t(n * ch));
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(index->points.data(), n, ch) =
      index->inks;
  index->tree = std::make_unique<flann::Index<flann::L2<double>>>(
      flann::Matrix<double>(index->points.data(), std::size_t(n), std::size_t(ch)), flann::KDTreeSingleIndexParams(8));
  index->tree->buildIndex();
  index_ = std::move(index);
}

Eigen::Index InkInterpolation::channels() const { return index_->inks.cols(); }

InterpolatedWeights InkInterpolation::interpolate(const Eigen::VectorXd& ink, std::optional<int> exclude) const {
  const Index& x = *index_;
  BISCALE_CHECK_EQ(ink.size(), x.inks.cols());
  const int k = options_.neighbours, want = std::min<int>(k + (exclude ? 1 : 0), int(x.inks.rows()));
  std::vector<double> query(ink.data(), ink.data() + ink.size());
  std::vector<std::size_t> found(static_cast<std::size_t>(want));
  std::vector<double> dist(static_cast<std::size_t>(want));
  flann::Matrix<std::size_t> fi(found.data(), 1, found.size());
  flann::Matrix<double> fd(dist.data(), 1, dist.size());
  x.tree->knnSearch(flann::Matrix<double>(query.data(), 1, query.size()), fi, fd, std::size_t(want),
                    flann::SearchParams(flann::FLANN_CHECKS_UNLIMITED));
  InterpolatedWeights out;
  for (int j = 0; j < want && int(out.neighbours.size()) < k; ++j)
    if (!exclude || int(found[std::size_t(j)]) != *exclude) out.neighbours.push_back(int(found[std::size_t(j)]));
  const Eigen::Index n = Eigen::Index(out.neighbours.size());
  const auto measured = [&](Eigen::Index j) { return x.inks.row(out.neighbours[std::size_t(j)]).transpose(); };
  if ((measured(0) - ink).squaredNorm() == 0.0) {  // a measured combination itself
    out.neighbours.resize(1);
    out.coefficients = {1.0};
    out.weights = x.weights.row(out.neighbours[0]).transpose();
    return out;
  }
  // Locally linear reconstruction weights: min ||c - sum w_k c_k||^2 with
  // sum w_k = 1, i.e. G w = 1 for G_jk = (c_j - c).(c_k - c), regularized.
  Eigen::MatrixXd z(x.inks.cols(), n);
  for (Eigen::Index j = 0; j < n; ++j) z.col(j) = measured(j) - ink;
  Eigen::MatrixXd g = z.transpose() * z;
  const double trace = g.trace();
  g.diagonal().array() += options_.regularization * (trace > 0.0 ? trace : 1.0);
  Eigen::VectorXd w = g.ldlt().solve(Eigen::VectorXd::Ones(n));
  w /= w.sum();
  Eigen::VectorXd mix = Eigen::VectorXd::Zero(x.weights.cols());
  for (Eigen::Index j = 0; j < n; ++j) mix += w[j] * x.weights.row(out.neighbours[std::size_t(j)]).transpose();
  out.coefficients.assign(w.data(), w.data() + n);
  // The valid weights nearest in the BRDF metric: min (v - mix)' G (v - mix).
  out.weights = bounded_weights(x.gram, x.gram * mix);
  return out;
}

}  // namespace biscale::gamut
