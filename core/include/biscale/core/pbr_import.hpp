#pragma once
// Import of a metallic-roughness PBR texture set into an SVBRDF of the
// anisotropic GGX microfacet model.
//
// Mapping (docs/formats.md, "PBR import"): base colour is sRGB-decoded;
// alpha = roughness^2; kd = base (1 - metalness); f0 = 0.04 (1 - metalness) +
// base metalness; an optional anisotropy map a in [-1, 1] (stored as
// (a + 1) / 2) stretches alpha along the tangent, alpha_x = alpha (1 + a),
// alpha_y = alpha (1 - a) (both clamped to the model's range). Normals and the
// optional tangent map are RGB-encoded (2c - 1) in the texture's tangent
// space, OpenGL (+Y up) or DirectX (-Y) convention.
#include <filesystem>
#include <optional>

#include "biscale/core/svbrdf.hpp"

namespace biscale {

enum class NormalConvention { OpenGL, DirectX };

struct PbrTextureSet {
  std::filesystem::path base_color;
  std::filesystem::path roughness;
  std::filesystem::path normal;
  std::optional<std::filesystem::path> metalness;   ///< absent: dielectric (0)
  std::optional<std::filesystem::path> anisotropy;  ///< absent: isotropic
  std::optional<std::filesystem::path> tangent;     ///< absent: +X of the texture
  NormalConvention convention = NormalConvention::OpenGL;

  /// Finds an ambientCG-style set in `dir` (*_Color, *_Roughness, *_Metalness,
  /// *_NormalGL or *_NormalDX, *_Anisotropy, *_Tangent; .jpg/.png/.tif).
  /// Throws biscale::Error naming the missing map.
  static PbrTextureSet find_in(const std::filesystem::path& dir);
};

struct PbrImportOptions {
  int width = 0;  ///< 0 keeps the textures' size
  int height = 0;
  double pixel_pitch_mm = 0.7;  ///< the paper's patch size
  /// Throws biscale::Error naming the field that is out of range.
  void validate() const;
};

/// Throws biscale::Error naming the file when a map is missing, unreadable or
/// of another size. Normals facing away from the surface are tilted up to the
/// horizon and reported in `report`.
Svbrdf import_pbr(const PbrTextureSet& set, const PbrImportOptions& options, SvbrdfReport* report = nullptr);

}  // namespace biscale
