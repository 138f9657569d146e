#include "biscale/mapping/printing_gamut.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <string>

#include "biscale/core/error.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {
namespace {

// The step of an evenly spaced, increasing axis (1 for a single value).
double axis_step(const std::vector<double>& axis, const char* name) {
  if (axis.empty()) throw Error(std::string("printing gamut: no ") + name + " values");
  if (axis.size() == 1) return 1.0;
  const double step = (axis.back() - axis.front()) / double(axis.size() - 1);
  for (std::size_t k = 1; k < axis.size(); ++k)
    if (!(step > 0.0) || std::abs(axis[k] - axis[k - 1] - step) > 1e-9 * std::max(1.0, step))
      throw Error(std::string("printing gamut: the ") + name + " values must increase evenly");
  return step;
}

}  // namespace

const char* to_string(PrintMode mode) {
  switch (mode) {
    case PrintMode::inks:
      return "inks";
    case PrintMode::heights:
      return "heights";
    case PrintMode::biscale:
      return "biscale";
  }
  return "unknown";
}

void PrintingGamutOptions::validate() const {
  axis_step(roughness, "roughness");
  axis_step(albedo, "albedo");
  for (double a : roughness)
    if (!(a >= 0.001 && a <= 2.0))
      throw Error("printing gamut: roughness " + std::to_string(a) + " is outside [0.001, 2]");
  if (!(f0 > 0.0 && f0 <= 1.0)) throw Error("printing gamut: f0 must be in (0, 1], not " + std::to_string(f0));
  if (!specular_colour.isFinite().all() || !(specular_colour > 0.0).all())
    throw Error("printing gamut: the specular colour's channels must be positive");
  // ks's largest channel is albedo / f0 times the colour's largest over its mean.
  const double peak = specular_colour.maxCoeff() / specular_colour.mean();
  for (double s : albedo)
    if (!(s >= 0.0 && s * peak <= f0))
      throw Error("printing gamut: specular albedo " + std::to_string(s) + " is outside [0, " +
                  std::to_string(f0 / peak) + "] (f0 over the colour's peak; ks would exceed 1)");
  if (!diffuse.isFinite().all() || (diffuse < 0.0).any() || (diffuse > 1.0).any())
    throw Error("printing gamut: the diffuse albedo must be in [0, 1]");
  if (!(bound > 0.0 && bound < 1.0)) throw Error("printing gamut: the error bound must be in (0, 1)");
  mapping.validate();
  printable.validate();
}

PrintingGamut printing_gamut(const gamut::Gamut& gamut, const PrintingGamutOptions& options,
                             const std::function<void(std::size_t, std::size_t)>& progress) {
  options.validate();
  const std::span<const CookTorrance> basis = gamut.data().basis;
  const MappingDomains domains(options.mapping);
  const VisibilityOptions exact{options.mapping.error_subdivisions};
  const std::size_t nr = options.roughness.size(), total = nr * options.albedo.size();
  PrintingGamut out;
  out.targets.resize(total);
  std::atomic<std::size_t> done{0};
  std::mutex report;
  tbb::parallel_for(std::size_t(0), total, [&](std::size_t t) {
    PrintingGamutTarget& r = out.targets[t];
    r.roughness = options.roughness[t % nr];
    r.albedo = options.albedo[t / nr];
    const Brdf brdf = CookTorrance{
        options.diffuse, Rgb(r.albedo / options.f0 * options.specular_colour / options.specular_colour.mean()),
        r.roughness, options.f0};
    const MappingTarget target = sample_target(brdf, domains);
    const auto equations = [&](const HeightField& field) {
      return weight_normal_equations(field, FacetVisibility(field, domains.error, exact), domains.error, basis,
                                     target.error);
    };
    // Inks alone: a flat patch, one ink combination.
    r.error[0] = one_ink_weights(equations(HeightField::flat(options.mapping.geometry)), gamut).error;
    // Heights alone: one BRDF on every facet while mapping, then one ink.
    BrdfMappingOptions one = options.mapping;
    one.one_brdf = true;
    r.error[1] = one_ink_weights(equations(map_brdf(target, basis, one, domains).patch.field), gamut).error;
    // Bi-scale: heights and a BRDF per facet, then each facet's ink; the
    // patches of the other two modes are bi-scale patches too, so the best.
    const BrdfMappingResult mapped = map_brdf(target, basis, options.mapping, domains);
    r.error[2] = std::min({printable_weights(equations(mapped.patch.field), mapped.patch.weights.transpose().reshaped(),
                                             gamut, options.printable)
                               .error,
                           r.error[0], r.error[1]});
    const std::size_t d = ++done;
    if (progress) {
      const std::lock_guard lock(report);
      progress(d, total);
    }
  });
  const double cell = axis_step(options.roughness, "roughness") * axis_step(options.albedo, "albedo");
  for (const PrintingGamutTarget& r : out.targets)
    for (std::size_t m = 0; m < kPrintModes.size(); ++m)
      if (r.error[m] < options.bound) {
        ++out.reproduced[m];
        out.area[m] += cell;
      }
  return out;
}

}  // namespace biscale::mapping
