#include "biscale/core/pbr_import.hpp"

#include <algorithm>
#include <cmath>

#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"

namespace fs = std::filesystem;

namespace biscale {
namespace {

// The smallest z a normal may have after import: normals at or below the
// horizon cannot shade anything and fail validation.
constexpr float kMinNormalZ = 0.01f;

std::optional<fs::path> find_map(const fs::path& dir, const std::string& suffix) {
  std::optional<fs::path> found;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string stem = entry.path().stem().string();
    const std::string ext = entry.path().extension().string();
    if (stem.size() >= suffix.size() && stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0 &&
        (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".tif" || ext == ".tiff")) {
      // Deterministic choice whatever the directory order.
      if (!found || entry.path() < *found) found = entry.path();
    }
  }
  return found;
}

ImageF load(const fs::path& path, int channels) {
  ImageF image = read_picture(path);
  if (image.channels != channels) {
    if (channels == 1 && image.channels == 3) {
      // Grey maps saved as RGB: use the first channel.
      ImageF grey(image.width, image.height, 1);
      for (std::size_t k = 0; k < grey.data.size(); ++k) grey.data[k] = image.data[3 * k];
      image = std::move(grey);
    } else {
      throw Error(path.string() + ": expected " + std::to_string(channels) + " channel(s), found " +
                  std::to_string(image.channels));
    }
  }
  return image;
}

}  // namespace

PbrTextureSet PbrTextureSet::find_in(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": not a directory");
  PbrTextureSet set;
  auto required = [&](const std::string& suffix, const char* what) {
    auto p = find_map(dir, suffix);
    if (!p) throw Error(dir.string() + ": no " + what + " map (a file named *" + suffix + ".jpg/.png/.tif)");
    return *p;
  };
  set.base_color = required("_Color", "base colour");
  set.roughness = required("_Roughness", "roughness");
  if (auto gl = find_map(dir, "_NormalGL")) {
    set.normal = *gl;
    set.convention = NormalConvention::OpenGL;
  } else if (auto dx = find_map(dir, "_NormalDX")) {
    set.normal = *dx;
    set.convention = NormalConvention::DirectX;
  } else {
    throw Error(dir.string() + ": no normal map (a file named *_NormalGL or *_NormalDX)");
  }
  set.metalness = find_map(dir, "_Metalness");
  set.anisotropy = find_map(dir, "_Anisotropy");
  set.tangent = find_map(dir, "_Tangent");
  return set;
}

void PbrImportOptions::validate() const {
  if (width < 0 || height < 0 || (width == 0) != (height == 0))
    throw Error("PBR import options: give both width and height, or neither (not " + std::to_string(width) + " x " +
                std::to_string(height) + ")");
  if (width > kMaxSvbrdfSide || height > kMaxSvbrdfSide)
    throw Error("PBR import options: a size of " + std::to_string(width) + " x " + std::to_string(height) +
                " pixels; an SVBRDF has at most " + std::to_string(kMaxSvbrdfSide) + " pixels per side");
  if (!(pixel_pitch_mm > 0.0 && pixel_pitch_mm <= 100.0))
    throw Error("PBR import options: pixel_pitch_mm must be in (0, 100], not " + std::to_string(pixel_pitch_mm));
}

Svbrdf import_pbr(const PbrTextureSet& set, const PbrImportOptions& options, SvbrdfReport* report) {
  options.validate();

  ImageF color = load(set.base_color, 3);
  const int w0 = color.width, h0 = color.height;
  auto same_size = [&](ImageF image, const fs::path& path) {
    if (image.width != w0 || image.height != h0)
      throw Error(path.string() + ": is " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                  ", but the base colour map " + set.base_color.string() + " is " + std::to_string(w0) + " x " +
                  std::to_string(h0));
    return image;
  };
  ImageF rough = same_size(load(set.roughness, 1), set.roughness);
  ImageF normal = same_size(load(set.normal, 3), set.normal);
  std::optional<ImageF> metal, aniso, tangent;
  if (set.metalness) metal = same_size(load(*set.metalness, 1), *set.metalness);
  if (set.anisotropy) aniso = same_size(load(*set.anisotropy, 1), *set.anisotropy);
  if (set.tangent) tangent = same_size(load(*set.tangent, 3), *set.tangent);

  // Decode before resampling so that averaging happens in linear units.
  for (float& v : color.data) v = float(srgb_to_linear(v));
  auto decode_vectors = [&](ImageF& image) {
    for (float& v : image.data) v = 2.0f * v - 1.0f;
    if (set.convention == NormalConvention::DirectX)
      for (std::size_t k = 1; k < image.data.size(); k += 3) image.data[k] = -image.data[k];
  };
  decode_vectors(normal);
  if (tangent) decode_vectors(*tangent);

  const int w = options.width ? options.width : w0, h = options.height ? options.height : h0;
  if (w != w0 || h != h0) {
    color = resize_image(color, w, h);
    rough = resize_image(rough, w, h);
    normal = resize_image(normal, w, h);
    if (metal) metal = resize_image(*metal, w, h);
    if (aniso) aniso = resize_image(*aniso, w, h);
    if (tangent) tangent = resize_image(*tangent, w, h);
  }

  Svbrdf s;
  s.width = w;
  s.height = h;
  s.pixel_pitch_mm = options.pixel_pitch_mm;
  SvbrdfParameterMaps maps;
  maps.model = &GgxMicrofacet::info();
  const std::size_t n = std::size_t(w) * h;
  maps.values.resize(n * 8);
  const ParamInfo& ax_info = maps.model->params[2];
  std::size_t tilted = 0;
  s.normals.resize(n);
  s.tangents.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const float m = metal ? std::clamp(metal->data[k], 0.0f, 1.0f) : 0.0f;
    const float alpha = std::clamp(rough.data[k], 0.0f, 1.0f) * std::clamp(rough.data[k], 0.0f, 1.0f);
    const float a = aniso ? std::clamp(2.0f * aniso->data[k] - 1.0f, -1.0f, 1.0f) : 0.0f;
    float* v = &maps.values[k * 8];
    for (int c = 0; c < 3; ++c) {
      const float base = std::clamp(color.data[3 * k + c], 0.0f, 1.0f);
      v[c] = base * (1.0f - m);
      v[3 + c] = 0.04f * (1.0f - m) + base * m;
    }
    v[6] = float(std::clamp(double(alpha * (1.0f + a)), ax_info.min, ax_info.max));
    v[7] = float(std::clamp(double(alpha * (1.0f - a)), ax_info.min, ax_info.max));

    Eigen::Vector3f nv(normal.data[3 * k], normal.data[3 * k + 1], normal.data[3 * k + 2]);
    if (!(nv.norm() > 1e-6f)) nv = Eigen::Vector3f::UnitZ();
    nv.normalize();
    if (nv.z() < kMinNormalZ) {
      Eigen::Vector2f xy = nv.head<2>();
      xy = xy.norm() > 0 ? Eigen::Vector2f(xy.normalized() * std::sqrt(1.0f - kMinNormalZ * kMinNormalZ))
                         : Eigen::Vector2f::Zero();
      nv = {xy.x(), xy.y(), xy.norm() > 0 ? kMinNormalZ : 1.0f};
      ++tilted;
    }
    s.normals[k] = nv;
    Eigen::Vector3f t = tangent
                            ? Eigen::Vector3f(tangent->data[3 * k], tangent->data[3 * k + 1], tangent->data[3 * k + 2])
                            : Eigen::Vector3f::UnitX();
    t -= t.dot(nv) * nv;
    if (t.norm() < 1e-3f) {
      t = Eigen::Vector3f::UnitX() - nv.x() * nv;
      if (t.norm() < 1e-3f) t = nv.cross(Eigen::Vector3f::UnitY());
    }
    s.tangents[k] = t.normalized();
  }
  s.reflectance = std::move(maps);
  if (tilted && report)
    report->warnings.push_back(set.normal.string() + ": " + std::to_string(tilted) +
                               " normals pointed at or below the horizon and were tilted up to z = 0.01");

  auto file_or_none = [](const std::optional<fs::path>& p) { return p ? p->string() : std::string(); };
  s.provenance = {{"source", "pbr-import"},
                  {"base_color", set.base_color.string()},
                  {"roughness", set.roughness.string()},
                  {"normal", set.normal.string()},
                  {"normal_convention", set.convention == NormalConvention::OpenGL ? "opengl" : "directx"},
                  {"metalness", file_or_none(set.metalness)},
                  {"anisotropy", file_or_none(set.anisotropy)},
                  {"tangent", file_or_none(set.tangent)},
                  {"source_size", {w0, h0}}};
  validate_svbrdf(s, "PBR import", report);
  return s;
}

}  // namespace biscale
