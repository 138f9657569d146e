#include "biscale/core/brdf_models.hpp"

#include <numeric>

#include "biscale/core/check.hpp"

namespace biscale {
namespace {

// Roughness below 1e-3 makes the tabulated domains alias and the quadratures
// meaningless; above 2 slopes of 60+ degrees dominate and the models stop
// being plausible surfaces.
constexpr double kMinAlpha = 1e-3;
constexpr double kMaxAlpha = 2.0;

constexpr std::array kLambertianParams{
    ParamInfo{"albedo", 3, 0.0, 1.0, "diffuse albedo"},
};
constexpr std::array kCookTorranceParams{
    ParamInfo{"kd", 3, 0.0, 1.0, "diffuse albedo"},
    ParamInfo{"ks", 3, 0.0, 1.0, "specular scale"},
    ParamInfo{"alpha", 1, kMinAlpha, kMaxAlpha, "Beckmann RMS slope"},
    ParamInfo{"f0", 1, 0.0, 1.0, "Schlick normal-incidence reflectance"},
};
constexpr std::array kMicrofacetParams{
    ParamInfo{"kd", 3, 0.0, 1.0, "diffuse albedo"},
    ParamInfo{"f0", 3, 0.0, 1.0, "Schlick normal-incidence reflectance"},
    ParamInfo{"alpha_x", 1, kMinAlpha, kMaxAlpha, "roughness along the tangent"},
    ParamInfo{"alpha_y", 1, kMinAlpha, kMaxAlpha, "roughness along the bitangent"},
};
constexpr std::array kWardParams{
    ParamInfo{"kd", 3, 0.0, 1.0, "diffuse albedo"},
    ParamInfo{"ks", 3, 0.0, 1.0, "specular albedo"},
    ParamInfo{"alpha_x", 1, kMinAlpha, kMaxAlpha, "slope deviation along the tangent"},
    ParamInfo{"alpha_y", 1, kMinAlpha, kMaxAlpha, "slope deviation along the bitangent"},
};

Rgb rgb_at(std::span<const double> v, int k) { return {v[k], v[k + 1], v[k + 2]}; }
void put_rgb(std::span<double> v, int k, const Rgb& c) {
  v[k] = c[0];
  v[k + 1] = c[1];
  v[k + 2] = c[2];
}

}  // namespace

int ModelInfo::value_count() const {
  return std::accumulate(params.begin(), params.end(), 0, [](int n, const ParamInfo& p) { return n + p.channels; });
}

const ModelInfo& Lambertian::info() {
  static const ModelInfo i{"lambertian", kLambertianParams, true};
  return i;
}
Lambertian Lambertian::from_values(std::span<const double> v) {
  BISCALE_CHECK_EQ(v.size(), std::size_t(3));
  return {rgb_at(v, 0)};
}
void Lambertian::to_values(std::span<double> v) const { put_rgb(v, 0, albedo); }

const ModelInfo& CookTorrance::info() {
  static const ModelInfo i{"cook-torrance", kCookTorranceParams, true};
  return i;
}
CookTorrance CookTorrance::from_values(std::span<const double> v) {
  BISCALE_CHECK_EQ(v.size(), std::size_t(8));
  return {rgb_at(v, 0), rgb_at(v, 3), v[6], v[7]};
}
void CookTorrance::to_values(std::span<double> v) const {
  put_rgb(v, 0, kd);
  put_rgb(v, 3, ks);
  v[6] = alpha;
  v[7] = f0;
}

template <>
const ModelInfo& Microfacet<BeckmannDistribution>::info() {
  static const ModelInfo i{"microfacet-beckmann", kMicrofacetParams, false};
  return i;
}
template <>
const ModelInfo& Microfacet<GgxDistribution>::info() {
  static const ModelInfo i{"microfacet-ggx", kMicrofacetParams, false};
  return i;
}
template <typename D>
Microfacet<D> Microfacet<D>::from_values(std::span<const double> v) {
  BISCALE_CHECK_EQ(v.size(), std::size_t(8));
  return {rgb_at(v, 0), rgb_at(v, 3), v[6], v[7]};
}
template <typename D>
void Microfacet<D>::to_values(std::span<double> v) const {
  put_rgb(v, 0, kd);
  put_rgb(v, 3, f0);
  v[6] = alpha_x;
  v[7] = alpha_y;
}
template struct Microfacet<BeckmannDistribution>;
template struct Microfacet<GgxDistribution>;

const ModelInfo& Ward::info() {
  static const ModelInfo i{"ward", kWardParams, false};
  return i;
}
Ward Ward::from_values(std::span<const double> v) {
  BISCALE_CHECK_EQ(v.size(), std::size_t(8));
  return {rgb_at(v, 0), rgb_at(v, 3), v[6], v[7]};
}
void Ward::to_values(std::span<double> v) const {
  put_rgb(v, 0, kd);
  put_rgb(v, 3, ks);
  v[6] = alpha_x;
  v[7] = alpha_y;
}

}  // namespace biscale
