#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <numeric>
#include <random>

#include "../common/test_util.hpp"
#include "biscale/gamut/ink_lookup.hpp"

namespace biscale::gamut {
namespace {

// A table of random entries under a random metric, searched against a
// brute-force scan of the same metric.
struct RandomTable {
  std::vector<std::vector<std::uint8_t>> inks;
  Eigen::MatrixXd weights, gram;

  RandomTable(int entries, int terms, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 0.25);
    std::uniform_int_distribution<int> level(0, 255);
    weights.resize(entries, terms);
    for (Eigen::Index e = 0; e < weights.rows(); ++e) {
      for (Eigen::Index m = 0; m < terms; ++m) weights(e, m) = u(rng);
      std::vector<std::uint8_t> ink(4);
      for (auto& v : ink) v = std::uint8_t(level(rng));
      inks.push_back(ink);
    }
    Eigen::MatrixXd a(terms, terms);
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = u(rng) - 0.125;
    gram = a.transpose() * a + 0.1 * Eigen::MatrixXd::Identity(terms, terms);
  }

  double metric(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
    const Eigen::VectorXd d = a - b;
    return d.dot(gram * d);
  }

  // Entries by increasing distance to `w`, ties by index.
  std::vector<int> ranked(const Eigen::VectorXd& w) const {
    std::vector<int> order(std::size_t(weights.rows()));
    std::iota(order.begin(), order.end(), 0);
    std::vector<double> d(order.size());
    for (int e : order) d[std::size_t(e)] = metric(weights.row(e).transpose(), w);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return d[std::size_t(a)] < d[std::size_t(b)]; });
    return order;
  }
};

TEST(InkLookup, EveryEntryLooksUpToItself) {
  const RandomTable t(300, 5, 1);
  const InkLookup lookup(t.inks, t.weights, t.gram);
  EXPECT_EQ(lookup.size(), 300u);
  for (Eigen::Index e = 0; e < t.weights.rows(); ++e) {
    const InkMatch m = lookup.query(t.weights.row(e).transpose());
    EXPECT_EQ(m.entry, int(e));
    EXPECT_EQ(m.ink, t.inks[std::size_t(e)]);
    EXPECT_LE(m.error, 1e-12);
  }
}

TEST(InkLookup, NearestEntriesAreTheMetricsNearestWithTheirRelativeError) {
  const RandomTable t(300, 5, 2);
  const InkLookup lookup(t.inks, t.weights, t.gram);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 0.4);  // some requests lie outside the table's spread
  for (int q = 0; q < 40; ++q) {
    Eigen::VectorXd w(5);
    for (Eigen::Index m = 0; m < w.size(); ++m) w[m] = u(rng);
    const std::vector<int> want = t.ranked(w);
    const std::vector<InkMatch> got = lookup.nearest(w, 4);
    ASSERT_EQ(got.size(), 4u);
    for (std::size_t k = 0; k < got.size(); ++k) {
      EXPECT_EQ(got[k].entry, want[k]) << "request " << q << ", rank " << k;
      // The documented error: ||sum (v - w)_m rho_m|| / ||sum w_m rho_m||.
      EXPECT_NEAR(got[k].error, std::sqrt(t.metric(got[k].weights, w) / w.dot(t.gram * w)), 1e-9);
    }
    EXPECT_EQ(lookup.query(w).entry, want[0]);
  }
  // More asked for than the table holds: all of it, nearest first.
  const RandomTable small(3, 2, 4);
  const InkLookup few(small.inks, small.weights, small.gram);
  const Eigen::VectorXd w = Eigen::VectorXd::Constant(2, 0.1);
  const std::vector<InkMatch> all = few.nearest(w, 10);
  ASSERT_EQ(all.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(all[k].entry, small.ranked(w)[k]);
}

TEST(InkLookup, RefusesMismatchedTablesAndRequests) {
  const RandomTable t(10, 3, 5);
  EXPECT_NE(test::error_of([&] { InkLookup({}, Eigen::MatrixXd(0, 3), t.gram); }).find("0 entries"), std::string::npos);
  EXPECT_NE(test::error_of([&] { InkLookup(t.inks, t.weights, Eigen::MatrixXd::Identity(4, 4)); }).find("basis of 4"),
            std::string::npos);
  const InkLookup lookup(t.inks, t.weights, t.gram);
  EXPECT_EQ(test::error_of([&] { lookup.query(Eigen::VectorXd::Zero(2)); }),
            "ink lookup: 2 weights given, the basis has 3 terms");
  EXPECT_NE(test::error_of([&] { lookup.nearest(Eigen::VectorXd::Zero(3), 0); }).find("not 0"), std::string::npos);
}

}  // namespace
}  // namespace biscale::gamut
