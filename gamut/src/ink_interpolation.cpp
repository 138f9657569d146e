#include "biscale/gamut/ink_interpolation.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <flann/flann.hpp>
#include <map>

#include "biscale/core/check.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"

namespace biscale::gamut {

struct InkInterpolation::Index {
  std::vector<ToneCurve> curves;
  Eigen::MatrixXd coordinates, weights, gram;  // coordinates: the inks through the tone curves
  std::vector<double> points;                  // the ink values, row-major, that FLANN indexes in place
  std::unique_ptr<flann::Index<flann::L2<double>>> tree;

  Eigen::VectorXd coordinates_of(const Eigen::VectorXd& ink) const {
    Eigen::VectorXd t(ink.size());
    for (Eigen::Index c = 0; c < ink.size(); ++c) t[c] = curves[std::size_t(c)](ink[c]);
    return t;
  }
};

std::string to_string(InkSpace space) { return space == InkSpace::tone ? "tone" : "coverage"; }

InkSpace ink_space_from_string(const std::string& name, const std::string& where) {
  if (name == "tone") return InkSpace::tone;
  if (name == "coverage") return InkSpace::coverage;
  throw Error(where + ": ink space must be \"tone\" or \"coverage\", not \"" + name + "\"");
}

ToneCurve::ToneCurve() : ToneCurve({0.0, 1.0}, {0.0, 1.0}) {}

ToneCurve::ToneCurve(std::vector<double> coverage, std::vector<double> linearised)
    : coverage_(std::move(coverage)), linearised_(std::move(linearised)) {
  const std::size_t n = coverage_.size();
  const auto increasing = [](const std::vector<double>& v) {
    for (std::size_t k = 1; k < v.size(); ++k)
      if (!(v[k] > v[k - 1])) return false;
    return v.front() == 0.0 && v.back() == 1.0;
  };
  if (n < 2 || linearised_.size() != n || !increasing(coverage_) || !increasing(linearised_))
    throw Error("tone curve: knots must increase from 0 to 1 in coverage and in the linearised value");
  // Fritsch-Carlson tangents: the weighted harmonic mean of the neighbouring
  // secants inside (monotone wherever the secants are), the three-point
  // one-sided estimate, bounded, at the ends.
  std::vector<double> h(n - 1), secant(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    h[k] = coverage_[k + 1] - coverage_[k];
    secant[k] = (linearised_[k + 1] - linearised_[k]) / h[k];
  }
  slopes_.assign(n, secant.front());
  if (n == 2) return;
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const double w1 = 2.0 * h[k] + h[k - 1], w2 = h[k] + 2.0 * h[k - 1];
    slopes_[k] = (w1 + w2) / (w1 / secant[k - 1] + w2 / secant[k]);
  }
  const auto end = [](double h0, double h1, double s0, double s1) {
    const double m = ((2.0 * h0 + h1) * s0 - h0 * s1) / (h0 + h1);
    return std::clamp(m, 0.0, 3.0 * s0);
  };
  slopes_.front() = end(h[0], h[1], secant[0], secant[1]);
  slopes_.back() = end(h[n - 2], h[n - 3], secant[n - 2], secant[n - 3]);
}

double ToneCurve::operator()(double c) const {
  c = std::clamp(c, 0.0, 1.0);
  const std::size_t j =
      std::size_t(std::upper_bound(coverage_.begin() + 1, coverage_.end() - 1, c) - coverage_.begin());
  const double h = coverage_[j] - coverage_[j - 1], t = (c - coverage_[j - 1]) / h;
  if (coverage_.size() == 2)
    return linearised_[0] + t * (linearised_[1] - linearised_[0]);  // exactly c for the identity
  const double t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * linearised_[j - 1] + (t3 - 2 * t2 + t) * h * slopes_[j - 1] +
         (-2 * t3 + 3 * t2) * linearised_[j] + (t3 - t2) * h * slopes_[j];
}

namespace {

ToneCurve tone_curve(const Eigen::MatrixXd& inks, const Eigen::MatrixXd& weights, const Eigen::MatrixXd& gram,
                     Eigen::Index channel) {
  std::vector<double> levels(inks.col(channel).data(), inks.col(channel).data() + inks.rows());
  std::sort(levels.begin(), levels.end());
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  if (levels.size() < 2) return ToneCurve();
  // Combinations that agree in every other channel, by their level here.
  std::map<std::vector<double>, std::vector<std::pair<std::size_t, Eigen::Index>>> groups;
  for (Eigen::Index k = 0; k < inks.rows(); ++k) {
    std::vector<double> others;
    for (Eigen::Index c = 0; c < inks.cols(); ++c)
      if (c != channel) others.push_back(inks(k, c));
    const std::size_t level =
        std::size_t(std::lower_bound(levels.begin(), levels.end(), inks(k, channel)) - levels.begin());
    groups[others].emplace_back(level, k);
  }
  const std::size_t intervals = levels.size() - 1;
  std::vector<double> distance(intervals, 0.0);
  std::vector<int> pairs(intervals, 0);
  for (auto& [others, members] : groups) {
    std::sort(members.begin(), members.end());
    for (std::size_t m = 1; m < members.size(); ++m) {
      if (members[m].first != members[m - 1].first + 1) continue;
      const Eigen::VectorXd diff = weights.row(members[m].second) - weights.row(members[m - 1].second);
      distance[members[m - 1].first] += std::sqrt(std::max(diff.dot(gram * diff), 0.0));
      ++pairs[members[m - 1].first];
    }
  }
  double found = 0.0, found_span = 0.0;
  for (std::size_t j = 0; j < intervals; ++j)
    if (pairs[j] > 0) {
      distance[j] /= pairs[j];
      found += distance[j];
      found_span += levels[j + 1] - levels[j];
    }
  if (!(found > 0.0)) return ToneCurve();
  const double mean_slope = found / found_span;
  std::vector<double> slope(intervals);
  for (std::size_t j = 0; j < intervals; ++j) {
    const double span = levels[j + 1] - levels[j];
    slope[j] = std::max(pairs[j] > 0 ? distance[j] / span : mean_slope, 1e-3 * mean_slope);
  }
  // Knots at the levels, and at 0 and 1 beyond them with the nearest slope.
  std::vector<double> knots, values;
  if (levels.front() > 0.0) knots.push_back(0.0);
  knots.insert(knots.end(), levels.begin(), levels.end());
  if (levels.back() < 1.0) knots.push_back(1.0);
  values.assign(knots.size(), 0.0);
  for (std::size_t k = 1; k < knots.size(); ++k) {
    const double mid = 0.5 * (knots[k - 1] + knots[k]);
    const std::size_t j = std::min<std::size_t>(
        intervals - 1, std::size_t(std::max<std::ptrdiff_t>(
                           0, std::upper_bound(levels.begin(), levels.end(), mid) - levels.begin() - 1)));
    values[k] = values[k - 1] + slope[j] * (knots[k] - knots[k - 1]);
  }
  const double total = values.back();
  for (double& t : values) t /= total;
  values.back() = 1.0;
  return ToneCurve(std::move(knots), std::move(values));
}

}  // namespace

std::vector<ToneCurve> estimate_tone_curves(const Eigen::MatrixXd& inks, const Eigen::MatrixXd& weights,
                                            const Eigen::MatrixXd& gram) {
  BISCALE_CHECK_EQ(inks.rows(), weights.rows());
  BISCALE_CHECK_EQ(weights.cols(), gram.rows());
  std::vector<ToneCurve> curves;
  for (Eigen::Index c = 0; c < inks.cols(); ++c) curves.push_back(tone_curve(inks, weights, gram, c));
  return curves;
}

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
  if (inks.size() > 0 && !(inks.minCoeff() >= 0.0 && inks.maxCoeff() <= 1.0))
    throw Error("ink interpolation: ink values must lie in [0, 1]");
  auto index = std::make_shared<Index>();
  index->curves = options.space == InkSpace::tone ? estimate_tone_curves(inks, weights, gram)
                                                  : std::vector<ToneCurve>(std::size_t(inks.cols()));
  index->coordinates.resize(inks.rows(), inks.cols());
  for (Eigen::Index k = 0; k < inks.rows(); ++k)
    index->coordinates.row(k) = index->coordinates_of(inks.row(k).transpose()).transpose();
  index->weights = std::move(weights);
  index->gram = std::move(gram);
  const Eigen::Index n = index->coordinates.rows(), ch = index->coordinates.cols();
  index->points.resize(std::size_t(n * ch));
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(index->points.data(), n, ch) =
      inks;
  index->tree = std::make_unique<flann::Index<flann::L2<double>>>(
      flann::Matrix<double>(index->points.data(), std::size_t(n), std::size_t(ch)), flann::KDTreeSingleIndexParams(8));
  index->tree->buildIndex();
  index_ = std::move(index);
}

Eigen::Index InkInterpolation::channels() const { return index_->coordinates.cols(); }

const std::vector<ToneCurve>& InkInterpolation::tone_curves() const { return index_->curves; }

InterpolatedWeights InkInterpolation::interpolate(const Eigen::VectorXd& ink, std::optional<int> exclude) const {
  const Index& x = *index_;
  BISCALE_CHECK_EQ(ink.size(), x.coordinates.cols());
  const int k = options_.neighbours, want = std::min<int>(k + (exclude ? 1 : 0), int(x.coordinates.rows()));
  const Eigen::VectorXd at = x.coordinates_of(ink);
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
  const auto measured = [&](Eigen::Index j) { return x.coordinates.row(out.neighbours[std::size_t(j)]).transpose(); };
  if ((measured(0) - at).squaredNorm() == 0.0) {  // a measured combination itself
    out.neighbours.resize(1);
    out.coefficients = {1.0};
    out.weights = x.weights.row(out.neighbours[0]).transpose();
    return out;
  }
  // Locally linear reconstruction weights: min ||c - sum w_k c_k||^2 with
  // sum w_k = 1, i.e. G w = 1 for G_jk = (c_j - c).(c_k - c), regularized.
  Eigen::MatrixXd z(x.coordinates.cols(), n);
  for (Eigen::Index j = 0; j < n; ++j) z.col(j) = measured(j) - at;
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
