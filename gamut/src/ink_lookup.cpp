#include "biscale/gamut/ink_lookup.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <flann/flann.hpp>
#include <limits>
#include <string>

#include "biscale/core/error.hpp"

namespace biscale::gamut {

struct InkLookup::Index {
  std::vector<std::vector<std::uint8_t>> inks;
  Eigen::MatrixXd weights;
  Eigen::MatrixXd lt;          // L' of the metric G = L L'
  std::vector<double> points;  // L' w per entry, row-major
  std::unique_ptr<flann::Index<flann::L2<double>>> tree;
};

InkLookup::InkLookup(std::vector<std::vector<std::uint8_t>> inks, Eigen::MatrixXd weights,
                     const Eigen::MatrixXd& gram) {
  if (inks.empty() || Eigen::Index(inks.size()) != weights.rows() || gram.rows() != weights.cols())
    throw Error("ink lookup: " + std::to_string(inks.size()) + " entries with " + std::to_string(weights.rows()) +
                " weight vectors of " + std::to_string(weights.cols()) + " terms (basis of " +
                std::to_string(gram.rows()) + ")");
  auto index = std::make_shared<Index>();
  Eigen::MatrixXd g = gram;
  g.diagonal().array() += 1e-12 * std::max(g.diagonal().maxCoeff(), 1e-300);  // a degenerate basis stays usable
  index->lt = Eigen::LLT<Eigen::MatrixXd>(g).matrixU();
  const Eigen::Index n = weights.rows(), terms = weights.cols();
  index->points.resize(std::size_t(n * terms));
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(index->points.data(), n, terms) =
      weights * index->lt.transpose();
  index->inks = std::move(inks);
  index->weights = std::move(weights);
  index->tree = std::make_unique<flann::Index<flann::L2<double>>>(
      flann::Matrix<double>(index->points.data(), std::size_t(n), std::size_t(terms)),
      flann::KDTreeSingleIndexParams(12));
  index->tree->buildIndex();
  index_ = std::move(index);
}

std::size_t InkLookup::size() const { return index_->inks.size(); }

InkMatch InkLookup::query(const Eigen::VectorXd& desired) const { return nearest(desired, 1).front(); }

std::vector<InkMatch> InkLookup::nearest(const Eigen::VectorXd& desired, int count) const {
  std::vector<InkMatch> out;
  for (int e : nearest_entries(desired, count)) out.push_back(match(e, desired));
  return out;
}

std::vector<int> InkLookup::nearest_entries(const Eigen::VectorXd& desired, int count) const {
  const Index& x = *index_;
  if (desired.size() != x.weights.cols())
    throw Error("ink lookup: " + std::to_string(desired.size()) + " weights given, the basis has " +
                std::to_string(x.weights.cols()) + " terms");
  if (count < 1)
    throw Error("ink lookup: at least one nearest combination must be asked for, not " + std::to_string(count));
  const std::size_t k = std::min(std::size_t(count), x.inks.size());
  Eigen::VectorXd q = x.lt * desired;
  std::vector<std::size_t> found(k);
  std::vector<double> dist(k);
  flann::Matrix<std::size_t> fi(found.data(), 1, k);
  flann::Matrix<double> fd(dist.data(), 1, k);
  x.tree->knnSearch(flann::Matrix<double>(q.data(), 1, std::size_t(q.size())), fi, fd, k,
                    flann::SearchParams(flann::FLANN_CHECKS_UNLIMITED));
  return {found.begin(), found.end()};
}

InkMatch InkLookup::match(int entry, const Eigen::VectorXd& desired) const {
  const Index& x = *index_;
  InkMatch m;
  m.entry = entry;
  m.ink = x.inks[std::size_t(entry)];
  m.weights = x.weights.row(Eigen::Index(entry)).transpose();
  const Eigen::VectorXd q = x.lt * desired;
  const double norm = q.norm(), d = (x.lt * m.weights - q).norm();
  m.error = norm > 0.0 ? d / norm : (d > 0.0 ? std::numeric_limits<double>::infinity() : 0.0);
  return m;
}

}  // namespace biscale::gamut
