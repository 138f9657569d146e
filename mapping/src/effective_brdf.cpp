#include "biscale/mapping/effective_brdf.hpp"

#include <tbb/parallel_for.h>

#include <cassert>

#include "biscale/core/error.hpp"

namespace biscale::mapping {
namespace {

// Adds facet f's term of Eq. 2 for `brdf` into `out` (flattened samples).
template <typename Out>
void add_facet_term(const HeightField& field, const FacetVisibility& vis, const AngularDomain& domain, int f,
                    const Brdf& brdf, Out&& out) {
  const Vec3 n = field.facet_normal(f);
  const ShadingFrame frame = facet_frame(n);
  const std::size_t ni = domain.incident.size();
  for (std::size_t o = 0; o < domain.outgoing.size(); ++o) {
    const Vec3& wo = domain.outgoing.directions[o];
    const double area = vis.projected_area(o), co = n.dot(wo);
    if (co <= 0.0 || area <= 0.0 || vis.fraction_out(f, o) == 0.0) continue;
    const Vec3 lo = frame.to_local(wo);
    for (std::size_t i = 0; i < ni; ++i) {
      const Vec3& wi = domain.incident.directions[i];
      const double ci = n.dot(wi);
      if (ci <= 0.0) continue;
      const double g = vis.gamma(f, i, o);
      if (g == 0.0) continue;
      const Rgb v = brdf.eval(frame.to_local(wi), lo) * (g * ci * co / area);
      out.template segment<3>(3 * Eigen::Index(o * ni + i)) += v.matrix();
    }
  }
}

}  // namespace

BrdfSamples effective_brdf(const HeightField& field, const FacetVisibility& visibility, const AngularDomain& domain,
                           std::span<const Brdf> facet_brdfs) {
  if (int(facet_brdfs.size()) != field.facet_count())
    throw Error("effective BRDF: " + std::to_string(facet_brdfs.size()) + " facet BRDFs for " +
                std::to_string(field.facet_count()) + " facets");
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(3 * Eigen::Index(domain.pair_count()));
  for (int f = 0; f < field.facet_count(); ++f)
    add_facet_term(field, visibility, domain, f, facet_brdfs[std::size_t(f)], sum);
  return Eigen::Map<const BrdfSamples>(sum.data(), sum.size() / 3, 3);
}

Eigen::MatrixXd effective_brdf_design(const HeightField& field, const FacetVisibility& visibility,
                                      const AngularDomain& domain, std::span<const Brdf> basis) {
  const Eigen::Index terms = Eigen::Index(basis.size());
  Eigen::MatrixXd design = Eigen::MatrixXd::Zero(3 * Eigen::Index(domain.pair_count()), field.facet_count() * terms);
  tbb::parallel_for(0, field.facet_count(), [&](int f) {
    for (Eigen::Index m = 0; m < terms; ++m)
      add_facet_term(field, visibility, domain, f, basis[std::size_t(m)], design.col(f * terms + m));
  });
  return design;
}

}  // namespace biscale::mapping
