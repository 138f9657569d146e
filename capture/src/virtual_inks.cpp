#include "biscale/capture/virtual_inks.hpp"

#include <cmath>

#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

using nlohmann::json;

namespace biscale::capture {
namespace {

Rgb rgb(const json& obj, const std::string& key, const std::string& where, double lo, double hi) {
  const json& v = json_util::require(obj, key, where);
  if (!v.is_array() || v.size() != 3) throw Error(where + ": field '" + key + "' must be [r, g, b]");
  Rgb c;
  for (int k = 0; k < 3; ++k) {
    if (!v[k].is_number()) throw Error(where + ": field '" + key + "' must be [r, g, b]");
    c[k] = v[k].get<double>();
    if (!(c[k] >= lo && c[k] <= hi))
      throw Error(where + ": field '" + key + "' values must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                  "]");
  }
  return c;
}

}  // namespace

VirtualInkSet VirtualInkSet::read(const std::filesystem::path& path) {
  const std::string where = path.string();
  if (!std::filesystem::exists(path)) throw Error(where + ": file not found");
  const json j = json_util::parse_file(path);
  json_util::require_format(j, "biscale-virtual-inks", 1, where);
  VirtualInkSet s;
  const json& base = json_util::require(j, "base_coat", where);
  const std::string bw = where + ": base_coat";
  s.base_kd_ = rgb(base, "kd", bw, 0.0, 1.0);
  s.base_ks_ = rgb(base, "ks", bw, 0.0, 1.0);
  s.base_alpha_ = json_util::get_number(base, "alpha", bw, 1e-3, 2.0);
  s.base_f0_ = json_util::get_number(base, "f0", bw, 0.0, 1.0);
  s.dot_gain_ = json_util::get_number(j, "dot_gain", where, 0.2, 5.0);
  s.softening_ = json_util::get_number(j, "path_softening", where, 0.01, 1000.0);
  const json& inks = json_util::require(j, "inks", where);
  if (!inks.is_array() || inks.empty()) throw Error(where + ": field 'inks' must be a non-empty array");
  for (const json& ink : inks) {
    const std::string iw = where + ": inks";
    const std::string name = json_util::get_string(ink, "name", iw);
    const std::string kind = json_util::get_string(ink, "kind", iw + " '" + name + "'");
    s.channels_.push_back(name);
    if (kind == "white") {
      if (s.white_ >= 0) throw Error(iw + ": only one white ink is supported");
      s.white_ = int(s.channels_.size()) - 1;
      s.white_albedo_ = rgb(ink, "albedo", iw + " '" + name + "'", 0.0, 1.0);
      s.cover_ = json_util::get_number(ink, "gloss_cover", iw + " '" + name + "'", 0.0, 1.0);
      s.roughening_ = json_util::get_number(ink, "roughening", iw + " '" + name + "'", 0.0, 20.0);
      s.absorption_.push_back(Rgb::Zero());
    } else if (kind == "colour") {
      s.absorption_.push_back(rgb(ink, "absorption", iw + " '" + name + "'", 0.0, 20.0));
    } else {
      throw Error(iw + " '" + name + "': field 'kind' must be \"colour\" or \"white\"");
    }
  }
  return s;
}

VirtualInkBrdf VirtualInkSet::brdf_continuous(const std::vector<double>& coverage) const {
  if (coverage.size() != channels_.size())
    throw Error("virtual inks: " + std::to_string(coverage.size()) + " coverages for " +
                std::to_string(channels_.size()) + " ink channels");
  Rgb sigma = Rgb::Zero();
  double w = 0.0;
  for (std::size_t k = 0; k < coverage.size(); ++k) {
    const double a = 1.0 - std::pow(1.0 - std::clamp(coverage[k], 0.0, 1.0), dot_gain_);
    if (int(k) == white_)
      w = a;
    else
      sigma += a * absorption_[k];
  }
  VirtualInkBrdf b;
  b.diffuse = (1.0 - w) * base_kd_ + w * white_albedo_;
  b.specular = (1.0 - cover_ * w) * base_ks_;
  b.alpha = base_alpha_ * (1.0 + roughening_ * w);
  b.f0 = base_f0_;
  b.sigma = sigma;
  b.softening = softening_;
  return b;
}

VirtualInkBrdf VirtualInkSet::brdf(const std::vector<std::uint8_t>& coverage) const {
  std::vector<double> c(coverage.size());
  for (std::size_t k = 0; k < c.size(); ++k) c[k] = coverage[k] / 255.0;
  return brdf_continuous(c);
}

}  // namespace biscale::capture
