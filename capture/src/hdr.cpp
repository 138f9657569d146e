#include "biscale/capture/hdr.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

namespace biscale::capture {
namespace {

constexpr const char* kFormat = "biscale-camera-response";
constexpr int kTableSize = 1024;

// Debevec's hat weight on [dark, saturated], zero outside.
double hat(double z, double lo, double hi) {
  if (z <= lo || z >= hi) return 0.0;
  const double mid = 0.5 * (lo + hi);
  return z <= mid ? (z - lo) / (mid - lo) : (hi - z) / (hi - mid);
}

void check_frames(std::span<const RawFrame> frames, const char* what) {
  if (frames.empty()) throw Error(std::string(what) + ": no frames");
  for (const RawFrame& f : frames) {
    if (f.pixels.width != frames[0].pixels.width || f.pixels.height != frames[0].pixels.height ||
        f.pixels.channels != 3 || f.bit_depth != frames[0].bit_depth)
      throw Error(std::string(what) + ": frames differ in size, channels or bit depth");
    if (!(f.exposure_s > 0.0)) throw Error(std::string(what) + ": a frame has no positive exposure time");
  }
}

}  // namespace

CameraResponse::CameraResponse(std::array<std::vector<double>, 3> tables) : tables_(std::move(tables)) {
  for (const auto& t : tables_) {
    if (t.size() < 2) throw Error("camera response: a table needs at least 2 values");
    for (std::size_t k = 0; k < t.size(); ++k)
      if (!std::isfinite(t[k]) || t[k] < 0.0 || (k && t[k] <= t[k - 1]))
        throw Error("camera response: tables must be finite, non-negative and strictly increasing");
  }
}

CameraResponse CameraResponse::linear() { return gamma(1.0); }

CameraResponse CameraResponse::gamma(double g) {
  if (!(g > 0.0) || g > 10.0) throw Error("camera response: gamma must be in (0, 10]");
  std::vector<double> t(kTableSize);
  for (int k = 0; k < kTableSize; ++k) t[k] = std::pow(double(k) / (kTableSize - 1), g);
  return CameraResponse({t, t, t});
}

double CameraResponse::exposure(int channel, double z) const {
  const auto& t = tables_[channel];
  const double p = std::clamp(z, 0.0, 1.0) * double(t.size() - 1);
  const std::size_t i = std::min(std::size_t(p), t.size() - 2);
  const double f = p - double(i);
  return (1.0 - f) * t[i] + f * t[i + 1];
}

nlohmann::json CameraResponse::to_json() const {
  return {{"format", kFormat},
          {"version", 1},
          {"meaning", "relative exposure X at evenly spaced normalized raw values z in [0, 1], per channel R, G, B"},
          {"tables", tables_}};
}

CameraResponse CameraResponse::from_json(const nlohmann::json& j, const std::string& where) {
  json_util::require_format(j, kFormat, 1, where);
  try {
    const auto t = json_util::require(j, "tables", where).get<std::vector<std::vector<double>>>();
    if (t.size() != 3) throw Error(where + ": field 'tables' must hold 3 tables (R, G, B)");
    return CameraResponse({t[0], t[1], t[2]});
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": field 'tables' must be 3 arrays of numbers (" + e.what() + ")");
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

CameraResponse CameraResponse::read(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw Error(path.string() + ": file not found");
  return from_json(json_util::parse_file(path), path.string());
}

CameraResponse load_response(const nlohmann::json& spec, const std::filesystem::path& base_dir,
                             const std::string& where) {
  if (spec.is_string() && spec.get<std::string>() == "linear") return CameraResponse::linear();
  if (spec.is_object() && spec.contains("gamma"))
    return CameraResponse::gamma(json_util::get_number(spec, "gamma", where, 0.05, 10.0));
  if (spec.is_object() && spec.contains("file")) {
    std::filesystem::path file = json_util::get_string(spec, "file", where);
    return CameraResponse::read(file.is_relative() ? base_dir / file : file);
  }
  throw Error(where + ": the camera response must be \"linear\", {\"gamma\": g} or {\"file\": \"response.json\"}");
}

void HdrOptions::validate() const {
  if (!(dark >= 0.0 && dark < saturated && saturated <= 1.0))
    throw Error("HDR options: dark = " + std::to_string(dark) + " and saturated = " + std::to_string(saturated) +
                " must satisfy 0 <= dark < saturated <= 1 (fractions of full scale)");
}

HdrImage merge_hdr(std::span<const RawFrame> bracket, const CameraResponse& response, const HdrOptions& options) {
  options.validate();
  check_frames(bracket, "HDR merge");
  const int w = bracket[0].pixels.width, h = bracket[0].pixels.height;
  HdrImage out;
  out.radiance = ImageF(w, h, 3);
  out.valid = Image<std::uint8_t>(w, h, 1, 1);
  // Shortest and longest exposure, for pixels no exposure measures well.
  std::size_t shortest = 0, longest = 0;
  for (std::size_t j = 0; j < bracket.size(); ++j) {
    if (bracket[j].exposure_s < bracket[shortest].exposure_s) shortest = j;
    if (bracket[j].exposure_s > bracket[longest].exposure_s) longest = j;
  }
  const double max = bracket[0].max_value();
  std::vector<std::size_t> saturated_rows(std::size_t(h), 0), dark_rows(std::size_t(h), 0);
  tbb::parallel_for(0, h, [&](int y) {
    for (int x = 0; x < w; ++x) {
      bool saturated = false, dark = false;
      for (int c = 0; c < 3; ++c) {
        double num = 0.0, den = 0.0;
        for (const RawFrame& f : bracket) {
          const double z = f.pixels.at(x, y, c) / max;
          const double wgt = hat(z, options.dark, options.saturated) * f.exposure_s;
          if (wgt <= 0.0) continue;
          num += wgt * response.exposure(c, z) / f.exposure_s;
          den += wgt;
        }
        if (den > 0.0) {
          out.radiance.at(x, y, c) = float(num / den);
          continue;
        }
        const double zs = bracket[shortest].pixels.at(x, y, c) / max;
        const RawFrame& f = zs >= options.saturated ? bracket[shortest] : bracket[longest];
        (zs >= options.saturated ? saturated : dark) = true;
        out.radiance.at(x, y, c) = float(response.exposure(c, f.pixels.at(x, y, c) / max) / f.exposure_s);
      }
      if (saturated || dark) out.valid.at(x, y) = 0;
      saturated_rows[std::size_t(y)] += saturated;
      dark_rows[std::size_t(y)] += dark && !saturated;
    }
  });
  for (int y = 0; y < h; ++y) {
    out.saturated += saturated_rows[std::size_t(y)];
    out.dark += dark_rows[std::size_t(y)];
  }
  return out;
}

void ResponseCalibrationOptions::validate() const {
  if (levels < 16 || levels > 4096)
    throw Error("response calibration options: levels must be 16 to 4096, not " + std::to_string(levels));
  if (!(smoothness >= 0.0 && std::isfinite(smoothness)))
    throw Error("response calibration options: smoothness must be non-negative and finite, not " +
                number_text(smoothness));
}

CameraResponse calibrate_response(std::span<const RawFrame> stack, const ResponseCalibrationOptions& options) {
  options.validate();
  const int levels = options.levels;
  const double smoothness = options.smoothness;
  check_frames(stack, "response calibration");
  if (stack.size() < 2) throw Error("response calibration: needs frames at 2 or more exposures");
  const int w = stack[0].pixels.width, h = stack[0].pixels.height;
  const double max = stack[0].max_value();
  // Sample pixels on a regular grid (deterministic).
  constexpr int kGrid = 20;
  std::vector<std::pair<int, int>> samples;
  for (int j = 0; j < kGrid; ++j)
    for (int i = 0; i < kGrid; ++i) samples.emplace_back((2 * i + 1) * w / (2 * kGrid), (2 * j + 1) * h / (2 * kGrid));
  auto bin = [&](double raw) { return std::clamp(int(raw / max * (levels - 1) + 0.5), 0, levels - 1); };
  auto weight = [&](int z) { return 1e-3 + hat((z + 0.5) / levels, 0.0, 1.0); };

  std::array<std::vector<double>, 3> tables;
  const int n = int(samples.size()), p = int(stack.size());
  for (int c = 0; c < 3; ++c) {
    const int rows = n * p + (levels - 2) + 1, cols = levels + n;
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(rows, cols);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(rows);
    int r = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < p; ++j, ++r) {
        const int z = bin(stack[j].pixels.at(samples[i].first, samples[i].second, c));
        const double wz = weight(z);
        a(r, z) = wz;
        a(r, levels + i) = -wz;
        b(r) = wz * std::log(stack[j].exposure_s);
      }
    for (int z = 1; z + 1 < levels; ++z, ++r) {
      const double wz = smoothness * weight(z);
      a(r, z - 1) = wz;
      a(r, z) = -2 * wz;
      a(r, z + 1) = wz;
    }
    a(r, levels / 2) = 1.0;  // fixes the unknown scale: g(mid) = 0
    const Eigen::VectorXd g = a.colPivHouseholderQr().solve(b);
    // Resample exp(g) onto the table, scaled so that X(1) = 1 and forced
    // increasing (the solve is smooth but not constrained).
    std::vector<double> t(kTableSize);
    for (int k = 0; k < kTableSize; ++k) {
      const double pz = double(k) / (kTableSize - 1) * (levels - 1);
      const int i0 = std::min(int(pz), levels - 2);
      const double f = pz - i0;
      t[k] = std::exp((1 - f) * g(i0) + f * g(i0 + 1));
    }
    for (int k = 1; k < kTableSize; ++k) t[k] = std::max(t[k], t[k - 1] * (1.0 + 1e-9) + 1e-12);
    const double top = t.back();
    for (double& v : t) v /= top;
    tables[c] = std::move(t);
  }
  return CameraResponse(std::move(tables));
}

}  // namespace biscale::capture
