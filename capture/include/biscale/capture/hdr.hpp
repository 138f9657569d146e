#pragma once
// Camera response and high-dynamic-range merging of exposure brackets.
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <span>
#include <vector>

#include "biscale/capture/devices.hpp"

namespace biscale::capture {

/// The inverse camera response per channel: relative sensor exposure X as a
/// function of the normalized raw value z = raw / max in [0, 1], tabulated at
/// evenly spaced z and interpolated linearly. Scale: X(1) = 1, full scale.
class CameraResponse {
 public:
  static CameraResponse linear();
  /// z = X^(1/gamma), i.e. X = z^gamma.
  static CameraResponse gamma(double gamma);
  /// Throws biscale::Error unless each table has >= 2 finite, increasing values.
  explicit CameraResponse(std::array<std::vector<double>, 3> tables);

  double exposure(int channel, double z) const;
  const std::array<std::vector<double>, 3>& tables() const { return tables_; }

  /// `biscale-camera-response` version 1 (docs/formats.md).
  nlohmann::json to_json() const;
  static CameraResponse from_json(const nlohmann::json& j, const std::string& where);
  static CameraResponse read(const std::filesystem::path& path);

 private:
  std::array<std::vector<double>, 3> tables_;
};

/// The response a rig names: "linear", {"gamma": g} or {"file": path},
/// relative paths resolved against `base_dir`.
CameraResponse load_response(const nlohmann::json& spec, const std::filesystem::path& base_dir,
                             const std::string& where);

struct HdrOptions {
  /// Raw values below `dark` or above `saturated` (fractions of full scale)
  /// carry no weight: black level noise and clipping must not leak into the merge.
  double dark = 0.01;
  double saturated = 0.95;
  /// Throws biscale::Error unless 0 <= dark < saturated <= 1.
  void validate() const;
};

struct HdrImage {
  ImageF radiance;            ///< 3 channels, relative exposure per second
  Image<std::uint8_t> valid;  ///< 1 where every channel had a trusted exposure
  std::size_t saturated = 0;  ///< pixels clipped even in the shortest exposure
  std::size_t dark = 0;       ///< pixels below the dark level even in the longest
};

/// Debevec & Malik's weighted merge: each trusted raw value z of exposure t
/// estimates X(z) / t, weighted by a hat function of z times t (longer
/// exposures are less noisy). A pixel with no trusted value keeps the
/// estimate of the nearest exposure and is marked invalid. Throws
/// biscale::Error when the frames disagree in size or bit depth.
HdrImage merge_hdr(std::span<const RawFrame> bracket, const CameraResponse& response, const HdrOptions& options = {});

struct ResponseCalibrationOptions {
  int levels = 256;          ///< raw value bins of the solve
  double smoothness = 50.0;  ///< weight of the second-difference term
  /// Throws biscale::Error naming the field that is out of range.
  void validate() const;
};

/// Recovers the inverse response from a stack of frames of a static scene at
/// known exposures (Debevec & Malik 1997): the log response at `levels` raw
/// bins and the log irradiance of sample pixels, by least squares with a
/// second-difference smoothness term. Throws biscale::Error for fewer than
/// two exposures or frames of different sizes.
CameraResponse calibrate_response(std::span<const RawFrame> stack, const ResponseCalibrationOptions& options = {});

}  // namespace biscale::capture
