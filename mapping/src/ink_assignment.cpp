#include "biscale/mapping/ink_assignment.hpp"

#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/effective_brdf.hpp"

namespace biscale::mapping {

InkAssignment assign_inks(const BiscalePatch& patch, const gamut::Gamut& gamut, const BrdfSamples& target,
                          const AngularDomain& domain, int subdivisions) {
  const auto& basis = gamut.data().basis;
  InkAssignment out{patch, {}, 0.0, 0.0};
  for (int f = 0; f < patch.field.facet_count(); ++f) {
    out.facets.push_back(gamut.lookup().query(patch.weights.row(f).transpose()));
    out.printed.weights.row(f) = out.facets.back().weights.transpose();
  }
  // One visibility serves both: the heights are the same.
  const FacetVisibility vis(patch.field, domain, {subdivisions});
  out.error_before =
      relative_brdf_error(target, effective_brdf(patch.field, vis, domain, basis, patch.weights), domain);
  out.error_after =
      relative_brdf_error(target, effective_brdf(patch.field, vis, domain, basis, out.printed.weights), domain);
  return out;
}

std::vector<ImageF> render_patch_slices(const HeightField& field, std::span<const CookTorrance> basis,
                                        std::span<const Eigen::MatrixXd> weight_sets, const Vec3& wo, int size,
                                        int subdivisions) {
  if (size < 2 || size > 8192) throw Error("slice size " + std::to_string(size) + " must be in 2..8192");
  AngularDomain domain;
  std::vector<std::pair<int, int>> pixels;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      if (const auto wi = slice_direction(x, y, size)) {
        domain.incident.directions.push_back(*wi);
        domain.incident.weights.push_back(1.0);
        pixels.emplace_back(x, y);
      }
  domain.outgoing.directions = {wo.normalized()};
  domain.outgoing.weights = {1.0};
  const FacetVisibility vis(field, domain, {subdivisions});
  std::vector<ImageF> images;
  for (const Eigen::MatrixXd& weights : weight_sets) {
    const BrdfSamples s = effective_brdf(field, vis, domain, basis, weights);
    ImageF& image = images.emplace_back(size, size, 3);
    for (std::size_t k = 0; k < pixels.size(); ++k)
      for (int c = 0; c < 3; ++c) image.at(pixels[k].first, pixels[k].second, c) = float(s(Eigen::Index(k), c));
  }
  return images;
}

}  // namespace biscale::mapping
