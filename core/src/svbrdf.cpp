#include "biscale/core/svbrdf.hpp"

#include <cmath>
#include <sstream>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/json_util.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace biscale {
namespace {

constexpr const char* kFormat = "biscale-svbrdf";
constexpr int kVersion = 1;
constexpr int kMaxSide = kMaxSvbrdfSide;
constexpr double kUnitTolerance = 1e-3;   // |length - 1| of normals and tangents
constexpr double kOrthoExact = 1e-5;      // |t.n| accepted silently
constexpr double kOrthoRepairable = 0.1;  // |t.n| re-orthogonalized with a warning

/// The file each map is stored in, for error messages and writing.
struct MapNames {
  std::vector<std::string> params;
  std::string index = "palette_index.exr";
  std::string normal = "normal.exr";
  std::string tangent = "tangent.exr";

  static MapNames canonical(const Svbrdf& s) {
    MapNames n;
    if (const auto* maps = std::get_if<SvbrdfParameterMaps>(&s.reflectance); maps && maps->model)
      for (const ParamInfo& p : maps->model->params) n.params.push_back(std::string(p.name) + ".exr");
    return n;
  }
};

std::string pixel_text(std::size_t k, int width) {
  return "pixel (" + std::to_string(k % width) + ", " + std::to_string(k / width) + ")";
}

void validate_impl(Svbrdf& s, const fs::path& dir, const MapNames& names, SvbrdfReport* report) {
  const std::string where = dir.string();
  if (s.width < 1 || s.height < 1 || s.width > kMaxSide || s.height > kMaxSide)
    throw Error(where + ": size " + std::to_string(s.width) + " x " + std::to_string(s.height) +
                " is invalid; expected 1.." + std::to_string(kMaxSide) + " pixels per side");
  if (!(s.pixel_pitch_mm > 0.0) || !(s.pixel_pitch_mm <= 1000.0))
    throw Error(where + ": pixel_pitch_mm = " + number_text(s.pixel_pitch_mm) + " must be in (0, 1000]");
  const std::size_t n = s.pixel_count();
  auto file = [&](const std::string& name) { return (dir / name).string(); };

  if (auto* maps = std::get_if<SvbrdfParameterMaps>(&s.reflectance)) {
    if (!maps->model) throw Error(where + ": parameter maps without a model");
    const ModelInfo& info = *maps->model;
    const int count = info.value_count();
    if (maps->values.size() != n * count)
      throw Error(where + ": parameter maps hold " + std::to_string(maps->values.size()) + " values, expected " +
                  std::to_string(n * count));
    std::vector<double> v(count);
    for (std::size_t k = 0; k < n; ++k) {
      for (int c = 0; c < count; ++c) v[c] = maps->values[k * count + c];
      const auto bad = check_values(info, v);
      if (!bad) continue;
      const std::string map = bad->param < names.params.size() ? names.params[bad->param] : "parameter maps";
      throw Error(file(map) + ": " + pixel_text(k, s.width) + ": " + bad->message);
    }
  } else {
    auto& pal = std::get<SvbrdfPalette>(s.reflectance);
    if (pal.brdfs.empty()) throw Error(where + ": the palette is empty");
    if (pal.specs.size() != pal.brdfs.size()) throw Error(where + ": palette specs and BRDFs do not agree");
    if (pal.index.size() != n)
      throw Error(file(names.index) + ": holds " + std::to_string(pal.index.size()) + " indices, expected " +
                  std::to_string(n));
    for (std::size_t k = 0; k < n; ++k)
      if (pal.index[k] >= pal.brdfs.size())
        throw Error(file(names.index) + ": " + pixel_text(k, s.width) + ": index " + std::to_string(pal.index[k]) +
                    " is past the palette's " + std::to_string(pal.brdfs.size()) + " entries");
  }

  if (s.normals.size() != n || s.tangents.size() != n)
    throw Error(where + ": normal and tangent maps must have one entry per pixel");
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector3f& nv = s.normals[k];
    if (!nv.allFinite()) throw Error(file(names.normal) + ": " + pixel_text(k, s.width) + ": normal is not finite");
    if (std::abs(nv.norm() - 1.0f) > kUnitTolerance)
      throw Error(file(names.normal) + ": " + pixel_text(k, s.width) + ": normal has length " + number_text(nv.norm()) +
                  ", expected unit length");
    if (!(nv.z() > 0.0f))
      throw Error(file(names.normal) + ": " + pixel_text(k, s.width) + ": normal (" + number_text(nv.x()) + ", " +
                  number_text(nv.y()) + ", " + number_text(nv.z()) +
                  ") is not in the upper hemisphere (z must be > 0)");
  }
  std::size_t repaired = 0, worst_k = 0;
  double worst = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    Eigen::Vector3f& t = s.tangents[k];
    const Eigen::Vector3f& nv = s.normals[k];
    if (!t.allFinite()) throw Error(file(names.tangent) + ": " + pixel_text(k, s.width) + ": tangent is not finite");
    if (std::abs(t.norm() - 1.0f) > kUnitTolerance)
      throw Error(file(names.tangent) + ": " + pixel_text(k, s.width) + ": tangent has length " +
                  number_text(t.norm()) + ", expected unit length");
    const double d = std::abs(double(t.dot(nv.normalized())));
    if (d <= kOrthoExact) continue;
    if (d > kOrthoRepairable)
      throw Error(file(names.tangent) + ": " + pixel_text(k, s.width) +
                  ": tangent is not orthogonal to the normal (|t.n| = " + number_text(d) + ", at most " +
                  number_text(kOrthoRepairable) + " can be repaired)");
    const Eigen::Vector3f nn = nv.normalized();
    t = (t - t.dot(nn) * nn).normalized();
    ++repaired;
    if (d > worst) {
      worst = d;
      worst_k = k;
    }
  }
  if (repaired && report)
    report->warnings.push_back(file(names.tangent) + ": " + std::to_string(repaired) +
                               " tangents were not orthogonal to their normals (worst |t.n| = " + number_text(worst) +
                               " at " + pixel_text(worst_k, s.width) + "); re-orthogonalized");
}

ImageF read_map(const fs::path& path, const std::vector<std::string>& channels, const Svbrdf& s) {
  const ImageF image = read_exr_float(path, channels);
  if (image.width != s.width || image.height != s.height)
    throw Error(path.string() + ": image is " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                ", but svbrdf.json says " + std::to_string(s.width) + " x " + std::to_string(s.height));
  for (std::size_t k = 0; k < image.data.size(); ++k)
    if (!std::isfinite(image.data[k]))
      throw Error(path.string() + ": " + pixel_text(k / channels.size(), s.width) + ": channel " +
                  channels[k % channels.size()] + " is not finite");
  return image;
}

std::vector<std::string> param_channels(const ParamInfo& p) {
  return p.channels == 3 ? std::vector<std::string>{"R", "G", "B"} : std::vector<std::string>{"Y"};
}

std::vector<Eigen::Vector3f> read_vectors(const fs::path& path, const Svbrdf& s) {
  const ImageF image = read_map(path, {"X", "Y", "Z"}, s);
  std::vector<Eigen::Vector3f> v(s.pixel_count());
  for (std::size_t k = 0; k < v.size(); ++k) v[k] = {image.data[3 * k], image.data[3 * k + 1], image.data[3 * k + 2]};
  return v;
}

void write_vectors(const fs::path& path, const std::vector<Eigen::Vector3f>& v, const Svbrdf& s) {
  ImageF image(s.width, s.height, 3);
  for (std::size_t k = 0; k < v.size(); ++k)
    for (int c = 0; c < 3; ++c) image.data[3 * k + c] = v[k][c];
  write_exr(path, image, {"X", "Y", "Z"});
}

std::string relative_name(const json& manifest, const char* section, const std::string& key, const std::string& where) {
  const std::string name = json_util::get_string(manifest, key, where + (section ? std::string(": ") + section : ""));
  if (name.empty() || fs::path(name).is_absolute() || name.find("..") != std::string::npos)
    throw Error(where + ": field '" + key + "' must name a file inside the SVBRDF folder, got '" + name + "'");
  return name;
}

}  // namespace

Brdf Svbrdf::brdf_at(int x, int y) const {
  const std::size_t k = std::size_t(y) * width + x;
  if (const auto* maps = std::get_if<SvbrdfParameterMaps>(&reflectance)) {
    const int count = maps->model->value_count();
    std::vector<double> v(maps->values.begin() + k * count, maps->values.begin() + (k + 1) * count);
    return make_analytic(*maps->model, v);
  }
  const auto& pal = std::get<SvbrdfPalette>(reflectance);
  return pal.brdfs[pal.index[k]];
}

ShadingFrame Svbrdf::frame_at(int x, int y) const {
  const std::size_t k = std::size_t(y) * width + x;
  return ShadingFrame::from_normal_tangent(normals[k].cast<double>(), tangents[k].cast<double>());
}

void validate_svbrdf(Svbrdf& svbrdf, const std::string& where, SvbrdfReport* report) {
  validate_impl(svbrdf, where, MapNames::canonical(svbrdf), report);
}

Svbrdf read_svbrdf(const fs::path& dir, SvbrdfReport* report) {
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": not an SVBRDF folder (no such directory)");
  const fs::path manifest_path = dir / "svbrdf.json";
  if (!fs::exists(manifest_path)) throw Error(manifest_path.string() + ": file not found");
  const json m = json_util::parse_file(manifest_path);
  const std::string where = manifest_path.string();
  json_util::require_format(m, kFormat, kVersion, where);

  Svbrdf s;
  s.width = int(json_util::get_integer(m, "width", where, 1, kMaxSide));
  s.height = int(json_util::get_integer(m, "height", where, 1, kMaxSide));
  s.pixel_pitch_mm = json_util::get_number(m, "pixel_pitch_mm", where, 1e-6, 1000.0);
  if (const auto it = m.find("provenance"); it != m.end()) s.provenance = *it;

  MapNames names;
  const json& refl = json_util::require(m, "reflectance", where);
  const std::string rwhere = where + ": reflectance";
  const std::string type = json_util::get_string(refl, "type", rwhere);
  if (type == "parameter-maps") {
    SvbrdfParameterMaps maps;
    try {
      maps.model = &analytic_model(json_util::get_string(refl, "model", rwhere));
    } catch (const Error& e) {
      throw Error(rwhere + ": " + e.what());
    }
    const json& files = json_util::require(refl, "maps", rwhere);
    const int count = maps.model->value_count();
    maps.values.resize(s.pixel_count() * count);
    int offset = 0;
    for (const ParamInfo& p : maps.model->params) {
      const std::string name = relative_name(files, nullptr, std::string(p.name), rwhere + ": maps");
      names.params.push_back(name);
      const ImageF image = read_map(dir / name, param_channels(p), s);
      for (std::size_t k = 0; k < s.pixel_count(); ++k)
        for (int c = 0; c < p.channels; ++c) maps.values[k * count + offset + c] = image.data[k * p.channels + c];
      offset += p.channels;
    }
    s.reflectance = std::move(maps);
  } else if (type == "palette") {
    SvbrdfPalette pal;
    const json& entries = json_util::require(refl, "palette", rwhere);
    if (!entries.is_array() || entries.empty()) throw Error(rwhere + ": field 'palette' must be a non-empty array");
    for (std::size_t e = 0; e < entries.size(); ++e) {
      const std::string ewhere = rwhere + ": palette[" + std::to_string(e) + "]";
      json spec = entries[e];
      pal.brdfs.push_back(brdf_from_json(spec, dir, ewhere));
      if (spec.contains("file"))
        spec["file"] = fs::absolute(dir / spec["file"].get<std::string>()).lexically_normal().string();
      pal.specs.push_back(std::move(spec));
    }
    names.index = relative_name(refl, nullptr, "index_map", rwhere);
    const ImageU32 index = read_exr_uint(dir / names.index, {"index"});
    if (index.width != s.width || index.height != s.height)
      throw Error((dir / names.index).string() + ": image is " + std::to_string(index.width) + " x " +
                  std::to_string(index.height) + ", but svbrdf.json says " + std::to_string(s.width) + " x " +
                  std::to_string(s.height));
    pal.index = index.data;
    s.reflectance = std::move(pal);
  } else {
    throw Error(rwhere + ": field 'type' must be \"parameter-maps\" or \"palette\", got \"" + type + "\"");
  }

  const bool has_normals = m.contains("normal_map"), has_tangents = m.contains("tangent_map");
  if (has_normals) {
    names.normal = relative_name(m, nullptr, "normal_map", where);
    s.normals = read_vectors(dir / names.normal, s);
  } else {
    s.normals.assign(s.pixel_count(), Eigen::Vector3f::UnitZ());
  }
  if (has_tangents) {
    names.tangent = relative_name(m, nullptr, "tangent_map", where);
    s.tangents = read_vectors(dir / names.tangent, s);
  } else if (has_normals) {
    // Default tangent: +X projected onto each pixel's tangent plane.
    s.tangents.resize(s.pixel_count());
    for (std::size_t k = 0; k < s.pixel_count(); ++k) {
      const Eigen::Vector3f& nv = s.normals[k];
      const Eigen::Vector3f t = Eigen::Vector3f::UnitX() - nv.x() * nv;
      s.tangents[k] =
          t.norm() > 1e-3f ? t.normalized() : Eigen::Vector3f(nv.cross(Eigen::Vector3f::UnitY()).normalized());
    }
  } else {
    s.tangents.assign(s.pixel_count(), Eigen::Vector3f::UnitX());
  }
  validate_impl(s, dir, names, report);
  return s;
}

void write_svbrdf(const fs::path& dir, const Svbrdf& svbrdf, bool overwrite) {
  Svbrdf s = svbrdf;
  validate_svbrdf(s, dir.string());
  const MapNames names = MapNames::canonical(s);
  write_directory_atomically(dir, overwrite, [&](const fs::path& tmp) {
    json m;
    m["format"] = kFormat;
    m["version"] = kVersion;
    m["width"] = s.width;
    m["height"] = s.height;
    m["pixel_pitch_mm"] = s.pixel_pitch_mm;
    json refl;
    if (const auto* maps = std::get_if<SvbrdfParameterMaps>(&s.reflectance)) {
      refl["type"] = "parameter-maps";
      refl["model"] = std::string(maps->model->name);
      const int count = maps->model->value_count();
      int offset = 0;
      for (std::size_t p = 0; p < maps->model->params.size(); ++p) {
        const ParamInfo& info = maps->model->params[p];
        ImageF image(s.width, s.height, info.channels);
        for (std::size_t k = 0; k < s.pixel_count(); ++k)
          for (int c = 0; c < info.channels; ++c)
            image.data[k * info.channels + c] = maps->values[k * count + offset + c];
        write_exr(tmp / names.params[p], image, param_channels(info));
        refl["maps"][std::string(info.name)] = names.params[p];
        offset += info.channels;
      }
    } else {
      const auto& pal = std::get<SvbrdfPalette>(s.reflectance);
      refl["type"] = "palette";
      refl["index_map"] = names.index;
      refl["palette"] = json::array();
      for (std::size_t e = 0; e < pal.specs.size(); ++e) {
        json spec = pal.specs[e];
        if (spec.contains("file")) {
          const fs::path src = spec["file"].get<std::string>();
          const std::string name = "palette/" + std::to_string(e) + "_" + src.filename().string();
          fs::create_directories(tmp / "palette");
          std::error_code ec;
          fs::copy_file(src, tmp / name, ec);
          if (ec) throw Error(src.string() + ": cannot copy palette file: " + ec.message());
          spec["file"] = name;
        }
        refl["palette"].push_back(spec);
      }
      ImageU32 index(s.width, s.height, 1);
      index.data = pal.index;
      write_exr(tmp / names.index, index, {"index"});
    }
    m["reflectance"] = refl;
    write_vectors(tmp / names.normal, s.normals, s);
    write_vectors(tmp / names.tangent, s.tangents, s);
    m["normal_map"] = names.normal;
    m["tangent_map"] = names.tangent;
    m["provenance"] = s.provenance;
    json_util::write_file(tmp / "svbrdf.json", m);
  });
}

}  // namespace biscale
