#include "biscale/core/brdf.hpp"

#include <array>
#include <sstream>

#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

namespace fs = std::filesystem;

namespace biscale {
namespace {

const std::array<const ModelInfo*, 5>& model_table() {
  static const std::array<const ModelInfo*, 5> t{&Lambertian::info(), &CookTorrance::info(),
                                                 &BeckmannMicrofacet::info(), &GgxMicrofacet::info(), &Ward::info()};
  return t;
}

std::string known_models() {
  std::string s;
  for (const ModelInfo* m : model_table()) s += std::string(s.empty() ? "" : ", ") + std::string(m->name);
  return s + ", rgl, merl, tabulated";
}

}  // namespace

std::string Brdf::kind() const {
  return std::visit(
      [](const auto& m) -> std::string {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, TabulatedBrdf>)
          return "tabulated";
        else if constexpr (std::is_same_v<M, RglBrdf>)
          return "rgl";
        else if constexpr (std::is_same_v<M, MerlBrdf>)
          return "merl";
        else
          return std::string(M::info().name);
      },
      model_);
}

bool Brdf::isotropic() const {
  return std::visit(
      [](const auto& m) {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, TabulatedBrdf>)
          return false;
        else if constexpr (std::is_same_v<M, RglBrdf> || std::is_same_v<M, MerlBrdf>)
          return true;
        else if constexpr (requires {
                             m.alpha_x;
                             m.alpha_y;
                           })
          return M::info().isotropic || m.alpha_x == m.alpha_y;
        else
          return M::info().isotropic;
      },
      model_);
}

std::span<const ModelInfo* const> analytic_models() { return model_table(); }

const ModelInfo& analytic_model(const std::string& name) {
  for (const ModelInfo* m : model_table())
    if (m->name == name) return *m;
  throw Error("unknown BRDF model '" + name + "'; expected one of: " + known_models());
}

Brdf make_analytic(const ModelInfo& info, std::span<const double> values) {
  if (&info == &Lambertian::info()) return Lambertian::from_values(values);
  if (&info == &CookTorrance::info()) return CookTorrance::from_values(values);
  if (&info == &BeckmannMicrofacet::info()) return BeckmannMicrofacet::from_values(values);
  if (&info == &GgxMicrofacet::info()) return GgxMicrofacet::from_values(values);
  return Ward::from_values(values);
}

std::optional<ValueProblem> check_values(const ModelInfo& info, std::span<const double> values) {
  std::size_t k = 0;
  for (std::size_t param = 0; param < info.params.size(); ++param) {
    const ParamInfo& p = info.params[param];
    for (int c = 0; c < p.channels; ++c, ++k) {
      const double v = values[k];
      if (!std::isfinite(v) || v < p.min || v > p.max) {
        std::string name(p.name);
        if (p.channels == 3) name += std::string("[") + "RGB"[c] + "]";
        return ValueProblem{param, name + " = " + number_text(v) + " is outside [" + number_text(p.min) + ", " +
                                       number_text(p.max) + "]"};
      }
    }
  }
  return std::nullopt;
}

nlohmann::json analytic_to_json(const Brdf& brdf) {
  return std::visit(
      [](const auto& m) -> nlohmann::json {
        using Model = std::decay_t<decltype(m)>;
        if constexpr (requires { Model::info(); }) {
          const ModelInfo& info = Model::info();
          std::vector<double> v(std::size_t(info.value_count()));
          m.to_values(v);
          nlohmann::json j = {{"model", info.name}};
          std::size_t k = 0;
          for (const ParamInfo& p : info.params) {
            j[std::string(p.name)] =
                p.channels == 1 ? nlohmann::json(v[k]) : nlohmann::json({v[k], v[k + 1], v[k + 2]});
            k += std::size_t(p.channels);
          }
          return j;
        } else {
          throw Error("a measured or tabulated BRDF has no analytic spec; refer to its file instead");
        }
      },
      brdf.model());
}

Brdf brdf_from_json(const nlohmann::json& spec, const fs::path& base_dir, const std::string& where) {
  const std::string model = json_util::get_string(spec, "model", where);
  if (model == "rgl" || model == "merl" || model == "tabulated") {
    fs::path file = json_util::get_string(spec, "file", where);
    if (file.is_relative()) file = base_dir / file;
    if (model == "rgl") return RglBrdf::read(file);
    if (model == "merl") return MerlBrdf::read(file);
    return TabulatedBrdf::read(file);
  }
  const ModelInfo& info = [&]() -> const ModelInfo& {
    try {
      return analytic_model(model);
    } catch (const Error& e) {
      throw Error(where + ": " + e.what());
    }
  }();
  std::vector<double> values;
  for (const ParamInfo& p : info.params) {
    const std::string key(p.name);
    const auto& v = json_util::require(spec, key, where);
    if (v.is_number() && p.channels == 3) {
      values.insert(values.end(), 3, v.get<double>());
    } else if (v.is_number()) {
      values.push_back(v.get<double>());
    } else if (v.is_array() && int(v.size()) == p.channels && p.channels == 3 &&
               std::all_of(v.begin(), v.end(), [](const auto& x) { return x.is_number(); })) {
      for (const auto& x : v) values.push_back(x.get<double>());
    } else {
      throw Error(where + ": field '" + key + "' of model '" + model + "' must be " +
                  (p.channels == 3 ? "a number or an array of 3 numbers (RGB)" : "a number"));
    }
  }
  for (const auto& item : spec.items()) {
    const std::string& key = item.key();
    if (key == "model") continue;
    if (std::none_of(info.params.begin(), info.params.end(), [&](const ParamInfo& p) { return p.name == key; }))
      throw Error(where + ": unknown field '" + key + "' for model '" + model + "'");
  }
  if (const auto bad = check_values(info, values)) throw Error(where + ": model '" + model + "': " + bad->message);
  return make_analytic(info, values);
}

Brdf load_brdf(const std::string& spec_or_path) {
  if (!spec_or_path.empty() && spec_or_path.front() == '{')
    return brdf_from_json(json_util::parse_text(spec_or_path, "BRDF spec"), fs::current_path(), "BRDF spec");
  const fs::path path(spec_or_path);
  const std::string ext = path.extension().string();
  if (ext == ".json") return brdf_from_json(json_util::parse_file(path), path.parent_path(), path.string());
  if (ext == ".bsdf") return RglBrdf::read(path);
  if (ext == ".binary") return MerlBrdf::read(path);
  if (ext == ".exr") return TabulatedBrdf::read(path);
  throw Error(spec_or_path +
              ": cannot tell the BRDF format; expected inline JSON ('{...}') or a file ending in "
              ".json, .bsdf (RGL), .binary (MERL) or .exr (tabulated)");
}

}  // namespace biscale
