#include "biscale/mapping/facet_weights.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "biscale/core/check.hpp"
#include "biscale/core/dense_products.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/nnls.hpp"
#include "biscale/mapping/effective_brdf.hpp"
#include "facet_terms.hpp"

namespace biscale::mapping {
namespace {

// The sums over pairs from which the Gram matrix and the right-hand side are
// assembled: with u_f = t_f (the facet's scale of Eq. 2 at the pair, over
// A(wo), times the square root of the pair weight) and v_fm = t_f sigma_m,
// uu = sum u u', uv = sum u v', vv = sum v v' (lower half), rd = sum u y_d',
// rs_fm = sum v_fm y_s,m, with y_d,m and y_s,m the target's channels
// weighted by kd_m / pi and ks_m.
struct PairSums {
  Eigen::MatrixXd uu, uv, vv, rd;
  Eigen::VectorXd rs;

  PairSums(Eigen::Index facets, Eigen::Index terms)
      : uu(Eigen::MatrixXd::Zero(facets, facets)),
        uv(Eigen::MatrixXd::Zero(facets, facets * terms)),
        vv(Eigen::MatrixXd::Zero(facets * terms, facets * terms)),
        rd(Eigen::MatrixXd::Zero(facets, terms)),
        rs(Eigen::VectorXd::Zero(facets * terms)) {}

  void operator+=(const PairSums& o) {
    uu += o.uu;
    uv += o.uv;
    vv += o.vv;
    rd += o.rd;
    rs += o.rs;
  }
};

}  // namespace

WeightNormalEquations weight_normal_equations(const Eigen::MatrixXd& design, const BrdfSamples& target,
                                              const AngularDomain& domain) {
  const Eigen::Index rows = 3 * Eigen::Index(domain.pair_count());
  if (design.rows() != rows || target.rows() != Eigen::Index(domain.pair_count()))
    throw Error("facet weights: the design (" + std::to_string(design.rows()) + " x " + std::to_string(design.cols()) +
                "), target and domain do not match");
  const Eigen::VectorXd d = detail::pair_weights(domain).cwiseSqrt().replicate(1, 3).transpose().reshaped();
  const Eigen::MatrixXd scaled = d.asDiagonal() * design;
  const Eigen::VectorXd y = d.cwiseProduct(Eigen::Map<const Eigen::VectorXd>(target.data(), rows));
  WeightNormalEquations out;
  out.gram = Eigen::MatrixXd::Zero(design.cols(), design.cols());
  add_gram_lower(scaled, out.gram);
  out.gram = out.gram.selfadjointView<Eigen::Lower>();
  out.rhs = scaled.transpose() * y;
  out.norm2 = y.squaredNorm();
  return out;
}

WeightNormalEquations weight_normal_equations(const HeightField& field, const FacetVisibility& visibility,
                                              const AngularDomain& domain, std::span<const CookTorrance> basis,
                                              const BrdfSamples& target) {
  const Eigen::Index facets = field.facet_count(), terms = Eigen::Index(basis.size());
  const std::size_t ni = domain.incident.size(), no = domain.outgoing.size();
  if (visibility.facet_count() != facets || visibility.incident_count() != ni || visibility.outgoing_count() != no ||
      target.rows() != Eigen::Index(domain.pair_count()))
    throw Error("facet weights: the visibility, target and domain do not match");
  const std::vector<double> area = projected_area(field, visibility, domain);
  const Eigen::VectorXd sqrt_w = detail::pair_weights(domain).cwiseSqrt();
  Eigen::Matrix3Xd kd(3, terms), ks(3, terms);
  for (Eigen::Index m = 0; m < terms; ++m) {
    kd.col(m) = basis[std::size_t(m)].kd.matrix() * kInvPi;
    ks.col(m) = basis[std::size_t(m)].ks.matrix();
  }
  const detail::ReciprocalRows rows(domain, area);
  // Each kept pair's factor of every facet's term there: its row's scale c,
  // the square root of its weight, and Eq. 2's division by A(wo).
  std::vector<double> pair_factor(domain.pair_count(), 0.0);
  for (std::size_t o = 0; o < no; ++o)
    for (std::size_t i = 0; i < ni; ++i)
      if (rows.has(i, o) && area[o] > 0.0) {
        const std::size_t p = domain.pair_index(i, o);
        pair_factor[p] = rows.scale(i, o) * sqrt_w[Eigen::Index(p)] / area[o];
      }
  // Blocks of outgoing directions, a few thousand rows each, summed in
  // `kChunks` fixed chunks and then in order: the same sums on any threads.
  constexpr int kChunks = 8;
  std::vector<std::size_t> block_start{0};
  for (std::size_t o = 1; o < no; ++o)
    if (rows.first(o) - rows.first(block_start.back()) >= 4096) block_start.push_back(o);
  block_start.push_back(no);
  const std::size_t blocks = block_start.size() - 1;
  std::size_t most_rows = 0;
  for (std::size_t b = 0; b < blocks; ++b)
    most_rows = std::max(most_rows, rows.first(block_start[b + 1]) - rows.first(block_start[b]));
  std::vector<PairSums> chunk(kChunks, PairSums(facets, terms));
  tbb::parallel_for(0, kChunks, [&](int c) {
    PairSums& sums = chunk[std::size_t(c)];
    // Allocated once: blocks differ in their row counts.
    Eigen::MatrixXd u_all(Eigen::Index(most_rows), facets), v_all(Eigen::Index(most_rows), facets * terms);
    Eigen::MatrixXd y_all(Eigen::Index(most_rows), 3);
    detail::PairGeometryBlock pairs;
    std::vector<Eigen::Index> row_of;
    for (std::size_t b = blocks * std::size_t(c) / kChunks; b < blocks * std::size_t(c + 1) / kChunks; ++b) {
      const std::size_t o0 = block_start[b], o1 = block_start[b + 1], r0 = rows.first(o0);
      const Eigen::Index count = Eigen::Index(rows.first(o1) - r0);
      auto u = u_all.topRows(count), v = v_all.topRows(count), y = y_all.topRows(count);
      u.setZero();
      v.setZero();
      for (Eigen::Index f = 0; f < facets; ++f) {
        const std::vector<VisiblePair>& all = visibility.visible_pairs(int(f));
        const auto by_pair = [](const VisiblePair& a, std::size_t p) { return a.pair < p; };
        const auto begin = std::lower_bound(all.begin(), all.end(), o0 * ni, by_pair);
        const auto end = std::lower_bound(begin, all.end(), o1 * ni, by_pair);
        pairs.clear();
        row_of.clear();
        detail::visit_facet_pairs(field, domain, int(f), std::span<const VisiblePair>(begin, end),
                                  [&](const detail::FacetPair& t) {
                                    const std::size_t i = t.pair - t.o * ni;
                                    if (!rows.has(i, t.o)) return;
                                    row_of.push_back(Eigen::Index(rows.row(i, t.o) - r0));
                                    pairs.add(t, pair_factor[t.pair] * t.scale);
                                  });
        if (row_of.empty()) continue;
        const Eigen::ArrayXXd sigma = pairs.specular_factors(basis);
        // Column by column: each one's rows lie together in memory.
        for (std::size_t k = 0; k < row_of.size(); ++k) u(row_of[k], f) = pairs.weight(k);
        for (Eigen::Index m = 0; m < terms; ++m) {
          auto column = v.col(f * terms + m);
          for (std::size_t k = 0; k < row_of.size(); ++k)
            column[row_of[k]] = pairs.weight(k) * sigma(Eigen::Index(k), m);
        }
      }
      // Each row's target: its pair's, and its mirror's (weighted as above).
      y.setZero();
      for (std::size_t o = o0; o < o1; ++o)
        for (std::size_t i = 0; i < ni; ++i) {
          if (!rows.has(i, o)) continue;
          const Eigen::Index p = Eigen::Index(domain.pair_index(i, o)), q = Eigen::Index(domain.pair_index(o, i));
          Eigen::RowVector3d t = sqrt_w[p] * target.row(p).matrix();
          if (const double s = rows.mirror_factor(i, o); s > 0.0) t += s * sqrt_w[q] * target.row(q).matrix();
          y.row(Eigen::Index(rows.row(i, o) - r0)) = t / rows.scale(i, o);
        }
      add_transposed_product(u, u, sums.uu);
      add_transposed_product(u, v, sums.uv);
      add_gram_lower(v, sums.vv);
      sums.rd.noalias() += u.transpose() * (y * kd);
      const Eigen::MatrixXd ys = y * ks;
      for (Eigen::Index f = 0; f < facets; ++f)
        for (Eigen::Index m = 0; m < terms; ++m) sums.rs[f * terms + m] += v.col(f * terms + m).dot(ys.col(m));
    }
  });
  PairSums sums = chunk.front();
  for (int c = 1; c < kChunks; ++c) sums += chunk[std::size_t(c)];
  sums.vv = sums.vv.selfadjointView<Eigen::Lower>();

  // Channel sums of the terms' coefficient products (the channels of a row).
  const Eigen::MatrixXd dd = kd.transpose() * kd, ds = kd.transpose() * ks, ss = ks.transpose() * ks;
  WeightNormalEquations out;
  const Eigen::Index n = facets * terms;
  out.gram.resize(n, n);
  for (Eigen::Index f = 0; f < facets; ++f)
    for (Eigen::Index m = 0; m < terms; ++m)
      for (Eigen::Index g = 0; g < facets; ++g)
        for (Eigen::Index k = 0; k < terms; ++k)
          out.gram(f * terms + m, g * terms + k) = dd(m, k) * sums.uu(f, g) + ds(m, k) * sums.uv(f, g * terms + k) +
                                                   ds(k, m) * sums.uv(g, f * terms + m) +
                                                   ss(m, k) * sums.vv(f * terms + m, g * terms + k);
  out.rhs = sums.rd.transpose().reshaped() + sums.rs;
  out.norm2 = (sqrt_w.array().square() * target.rowwise().squaredNorm()).sum();
  return out;
}

WeightNormalEquations shared_facet_equations(const WeightNormalEquations& equations, int terms) {
  const Eigen::Index m = terms, n = equations.rhs.size();
  if (m < 1 || n % m != 0 || equations.gram.rows() != n)
    throw Error("shared facet weights: normal equations of " + std::to_string(n) + " variables do not hold whole " +
                "facets of " + std::to_string(terms) + " terms");
  WeightNormalEquations shared{Eigen::MatrixXd::Zero(m, m), Eigen::VectorXd::Zero(m), equations.norm2};
  for (Eigen::Index f = 0; f < n; f += m) {
    shared.rhs += equations.rhs.segment(f, m);
    for (Eigen::Index g = 0; g < n; g += m) shared.gram += equations.gram.block(f, g, m, m);
  }
  return shared;
}

FacetWeights solve_facet_weights(const WeightNormalEquations& equations, int terms,
                                 const IterativeWeightsOptions& iterative) {
  const Eigen::Index n = equations.gram.rows();
  if (terms < 1 || n % terms != 0 || equations.gram.cols() != n || equations.rhs.size() != n)
    throw Error("facet weights: the normal equations (" + std::to_string(n) + " x " +
                std::to_string(equations.gram.cols()) + ") do not hold whole facets of " + std::to_string(terms) +
                " terms");
  FacetWeights out;
  out.weights = bounded_weights(equations.gram, equations.rhs, terms, iterative);
  out.error = weights_error(equations, out.weights);
  return out;
}

double weights_error(const WeightNormalEquations& equations, const Eigen::VectorXd& weights) {
  BISCALE_CHECK_EQ(weights.size(), equations.rhs.size());
  if (!(equations.norm2 > 0.0)) return 0.0;
  // Rounding can take the residual of an exact fit a hair below zero.
  const double residual = weights.dot(equations.gram * weights - 2.0 * equations.rhs) + equations.norm2;
  return std::sqrt(std::max(0.0, residual) / equations.norm2);
}

}  // namespace biscale::mapping
