#include "biscale/mapping/effective_brdf.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>

#include "biscale/core/error.hpp"
#include "facet_terms.hpp"

namespace biscale::mapping {
namespace {

void check_facets(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                  Eigen::Index facets) {
  if (facets != field.facet_count())
    throw Error("effective BRDF: " + std::to_string(facets) + " facet BRDFs for " +
                std::to_string(field.facet_count()) + " facets");
  if (visibility.facet_count() != field.facet_count() || visibility.incident_count() != domain.incident.size() ||
      visibility.outgoing_count() != domain.outgoing.size())
    throw Error("effective BRDF: the visibility was computed for another patch size or domain");
}

// sum_f (facet term of Eq. 2) with the facet BRDF `eval(f, n_f, wi, wo)`
// (directions in the patch frame), facets summed in order so that the result
// does not depend on threads.
template <typename Eval>
BrdfSamples accumulate(const HeightField& field, const FacetVisibility& vis, const AngularDomain& domain, Eval&& eval) {
  const std::vector<double> area = projected_area(field, vis, domain);
  BrdfSamples sum = BrdfSamples::Zero(Eigen::Index(domain.pair_count()), 3);
  for (int f = 0; f < field.facet_count(); ++f) {
    const Vec3 n = field.facet_normal(f);
    detail::visit_facet_pairs(field, vis, domain, f, [&](const detail::FacetPair& t) {
      sum.row(Eigen::Index(t.pair)) += (eval(f, n, t.wi, t.wo) * (t.scale / area[t.o])).transpose();
    });
  }
  return sum;
}

}  // namespace

std::vector<double> projected_area(const HeightField& field, const FacetVisibility& visibility,
                                   const AngularDomain& domain) {
  std::vector<double> area(domain.outgoing.size(), 0.0);
  for (int f = 0; f < field.facet_count(); ++f) detail::add_projected_area(field, visibility, domain, f, area);
  return area;
}

BrdfSamples effective_brdf(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                           std::span<const Brdf> facet_brdfs) {
  check_facets(field, visibility, domain, Eigen::Index(facet_brdfs.size()));
  return accumulate(field, visibility, domain, [&](int f, const Vec3& n, const Vec3& wi, const Vec3& wo) {
    const ShadingFrame frame = facet_frame(n);
    return facet_brdfs[std::size_t(f)].eval(frame.to_local(wi), frame.to_local(wo));
  });
}

BrdfSamples effective_brdf(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                           std::span<const CookTorrance> basis, const Eigen::MatrixXd& weights) {
  check_facets(field, visibility, domain, weights.rows());
  if (weights.cols() != Eigen::Index(basis.size()))
    throw Error("effective BRDF: " + std::to_string(weights.cols()) + " weights per facet for " +
                std::to_string(basis.size()) + " basis BRDFs");
  // Eq. 6 on every pair a facet sees, vectorized over the pairs of blocks of
  // outgoing directions; each pair sums its facets in order, so the result
  // does not depend on threads. A symmetric domain's mirror pairs follow.
  const std::vector<double> area = projected_area(field, visibility, domain);
  const detail::ReciprocalRows rows(domain, area);
  const std::size_t ni = domain.incident.size(), no = domain.outgoing.size();
  const Eigen::Index terms = weights.cols();
  Eigen::MatrixX3d ks(terms, 3), kd(terms, 3);
  for (Eigen::Index m = 0; m < terms; ++m) {
    ks.row(m) = basis[std::size_t(m)].ks.matrix().transpose();
    kd.row(m) = kInvPi * basis[std::size_t(m)].kd.matrix().transpose();
  }
  BrdfSamples sum = BrdfSamples::Zero(Eigen::Index(domain.pair_count()), 3);
  const std::size_t per_block = std::max<std::size_t>(1, 4096 / std::max<std::size_t>(1, ni));
  tbb::parallel_for(std::size_t(0), (no + per_block - 1) / per_block, [&](std::size_t b) {
    const std::size_t o0 = b * per_block, o1 = std::min(no, o0 + per_block);
    detail::PairGeometryBlock pairs;
    std::vector<std::uint32_t> pair_of;
    for (int f = 0; f < field.facet_count(); ++f) {
      const std::vector<VisiblePair>& all = visibility.visible_pairs(f);
      const auto by_pair = [](const VisiblePair& a, std::size_t p) { return a.pair < p; };
      const auto begin = std::lower_bound(all.begin(), all.end(), o0 * ni, by_pair);
      const auto end = std::lower_bound(begin, all.end(), o1 * ni, by_pair);
      pairs.clear();
      pair_of.clear();
      detail::visit_facet_pairs(field, domain, f, std::span<const VisiblePair>(begin, end),
                                [&](const detail::FacetPair& t) {
                                  if (!rows.has(t.pair - t.o * ni, t.o)) return;
                                  pair_of.push_back(std::uint32_t(t.pair));
                                  pairs.add(t, t.scale / area[t.o]);
                                });
      if (pair_of.empty()) continue;
      const Eigen::RowVector3d diffuse = weights.row(f) * kd;
      const Eigen::MatrixX3d specular = weights.row(f).transpose().asDiagonal() * ks;
      const Eigen::MatrixX3d mixture = (pairs.specular_factors(basis).matrix() * specular).rowwise() + diffuse;
      for (std::size_t k = 0; k < pair_of.size(); ++k)
        sum.row(Eigen::Index(pair_of[k])) += pairs.weight(k) * mixture.row(Eigen::Index(k)).array();
    }
  });
  if (rows.mirrored())
    for (std::size_t o = 0; o < no; ++o)
      for (std::size_t i = 0; i < o; ++i)
        sum.row(Eigen::Index(domain.pair_index(o, i))) =
            rows.mirror_factor(i, o) * sum.row(Eigen::Index(domain.pair_index(i, o)));
  return sum;
}

Eigen::MatrixXd effective_brdf_design(const HeightField& field, const FacetVisibility& visibility,
                                      const AngularDomain& domain, std::span<const CookTorrance> basis) {
  check_facets(field, visibility, domain, field.facet_count());
  const Eigen::Index terms = Eigen::Index(basis.size());
  const std::vector<double> area = projected_area(field, visibility, domain);
  Eigen::MatrixXd design = Eigen::MatrixXd::Zero(3 * Eigen::Index(domain.pair_count()), field.facet_count() * terms);
  tbb::parallel_for(0, field.facet_count(), [&](int f) {
    const Vec3 n = field.facet_normal(f);
    detail::visit_facet_pairs(field, visibility, domain, f, [&](const detail::FacetPair& t) {
      const auto pair = CookTorrance::PairGeometry::about(n, t.wi, t.wo);
      for (Eigen::Index m = 0; m < terms; ++m)
        design.col(f * terms + m).segment<3>(3 * Eigen::Index(t.pair)) +=
            (basis[std::size_t(m)].eval(pair) * (t.scale / area[t.o])).matrix();
    });
  });
  return design;
}

}  // namespace biscale::mapping
