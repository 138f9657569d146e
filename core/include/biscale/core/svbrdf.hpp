#pragma once
// Spatially-varying BRDF with per-pixel shading frames (paper Sec. 3, "Input
// Surface Reflectance"): an Nx x Ny grid on the XY plane with a pixel pitch in
// millimetres. Each pixel has a BRDF - either parameters of one analytic model
// (parameter maps) or an index into a palette of BRDFs, which may be measured
// or tabulated - and a normal and tangent defining its local frame.
//
// On disk: a folder with svbrdf.json and OpenEXR maps (docs/formats.md).
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

#include "biscale/core/brdf.hpp"
#include "biscale/core/rotated_brdf.hpp"

namespace biscale {

/// The longest side of an SVBRDF (docs/formats.md).
inline constexpr int kMaxSvbrdfSide = 16384;

struct SvbrdfParameterMaps {
  const ModelInfo* model = nullptr;
  /// value_count() floats per pixel, pixels row-major (y * width + x), values
  /// in the order of model->params.
  std::vector<float> values;
};

struct SvbrdfPalette {
  std::vector<Brdf> brdfs;
  /// The JSON spec of each entry; "file" entries hold the absolute path of
  /// their data file.
  std::vector<nlohmann::json> specs;
  std::vector<std::uint32_t> index;  ///< per pixel, row-major
};

struct Svbrdf {
  int width = 0;
  int height = 0;
  double pixel_pitch_mm = 0.7;
  std::variant<SvbrdfParameterMaps, SvbrdfPalette> reflectance;
  std::vector<Eigen::Vector3f> normals;   ///< unit, z > 0, row-major
  std::vector<Eigen::Vector3f> tangents;  ///< unit, orthogonal to the normal
  /// Free-form description of where the data came from, kept in the manifest.
  nlohmann::json provenance = nlohmann::json::object();

  std::size_t pixel_count() const { return std::size_t(width) * height; }
  Brdf brdf_at(int x, int y) const;
  ShadingFrame frame_at(int x, int y) const;
  /// rho(n_x, t_x, x, wi, wo) of Eq. 1.
  RotatedBrdf rotated_brdf_at(int x, int y) const { return {brdf_at(x, y), frame_at(x, y)}; }
};

/// What validation found and fixed without failing.
struct SvbrdfReport {
  std::vector<std::string> warnings;
};

/// Checks everything docs/formats.md promises about an SVBRDF: sizes agree,
/// values finite and in range, normals unit and in the upper hemisphere,
/// tangents unit and orthogonal to their normals. Tangents that are slightly
/// off (|t.n| <= 0.1) are re-orthogonalized and reported as a warning.
/// Throws biscale::Error naming `where`, the field and the pixel.
void validate_svbrdf(Svbrdf& svbrdf, const std::string& where, SvbrdfReport* report = nullptr);

/// Reads and validates an SVBRDF folder.
Svbrdf read_svbrdf(const std::filesystem::path& dir, SvbrdfReport* report = nullptr);

/// Validates, then writes the folder atomically; palette data files are copied
/// into dir/palette/. An existing folder is replaced only with `overwrite`.
void write_svbrdf(const std::filesystem::path& dir, const Svbrdf& svbrdf, bool overwrite = false);

}  // namespace biscale
