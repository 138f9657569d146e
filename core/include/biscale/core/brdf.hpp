#pragma once
// Brdf: any of biscale's BRDF models as one value type, and its JSON spec.
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "biscale/core/brdf_models.hpp"
#include "biscale/core/measured_brdf.hpp"
#include "biscale/core/tabulated_brdf.hpp"

namespace biscale {

using BrdfModel =
    std::variant<Lambertian, CookTorrance, BeckmannMicrofacet, GgxMicrofacet, Ward, TabulatedBrdf, RglBrdf, MerlBrdf>;

/// A BRDF in its local frame. Cheap to copy: measured and tabulated data are
/// shared, immutable.
class Brdf {
 public:
  template <typename Model>
  requires std::is_constructible_v<BrdfModel, Model> Brdf(Model model)
      : model_(std::move(model)) {}  // NOLINT: implicit by design

  /// rho(wi, wo), linear RGB, no cosine.
  Rgb eval(const Vec3& wi, const Vec3& wo) const {
    return std::visit([&](const auto& m) { return m.eval(wi, wo); }, model_);
  }
  /// rho(wi, wo) cos(theta_i): the quantity compared by the error metric.
  Rgb eval_cosine(const Vec3& wi, const Vec3& wo) const { return eval(wi, wo) * std::max(wi.z(), 0.0); }

  /// "lambertian", "cook-torrance", ..., "tabulated", "rgl", "merl".
  std::string kind() const;
  /// Whether this BRDF depends on phi_o - phi_i only: its model is
  /// isotropic, or its two roughnesses are equal.
  bool isotropic() const;
  const BrdfModel& model() const { return model_; }

 private:
  BrdfModel model_;
};

/// The analytic models, for specs and parameter maps.
std::span<const ModelInfo* const> analytic_models();
/// Throws biscale::Error listing the known models when `name` is not one.
const ModelInfo& analytic_model(const std::string& name);
/// An analytic model from its values, in the order of ModelInfo::params;
/// values are assumed validated.
Brdf make_analytic(const ModelInfo& info, std::span<const double> values);
/// The first value outside its parameter's range.
struct ValueProblem {
  std::size_t param;    ///< index into ModelInfo::params
  std::string message;  ///< e.g. "alpha = -1 is outside [0.001, 2]"
};
/// Checks `values` against the ranges of `info`.
std::optional<ValueProblem> check_values(const ModelInfo& info, std::span<const double> values);

/// Builds a BRDF from a JSON spec:
///   {"model": "cook-torrance", "kd": [r, g, b], "ks": [r, g, b], "alpha": a, "f0": f}
///   {"model": "rgl" | "merl" | "tabulated", "file": "path"}
/// RGB parameters also accept one number for grey. Relative file paths are
/// resolved against `base_dir`. Errors name `where` and the field.
Brdf brdf_from_json(const nlohmann::json& spec, const std::filesystem::path& base_dir, const std::string& where);

/// The JSON spec of an analytic BRDF, as brdf_from_json reads it back.
/// Measured and tabulated BRDFs (which are files) throw biscale::Error.
nlohmann::json analytic_to_json(const Brdf& brdf);

/// Reads a BRDF named on the command line or in a manifest: inline JSON
/// (starting with '{'), a .json spec file, an RGL .bsdf, a MERL .binary or a
/// biscale tabulated .exr.
Brdf load_brdf(const std::string& spec_or_path);

}  // namespace biscale
