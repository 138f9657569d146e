#include "biscale/capture/virtual_lab.hpp"

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <map>

#include "biscale/core/brdf_models.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

using nlohmann::json;

namespace biscale::capture {
namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A small counter-based generator: the same numbers on every platform.
struct Rng {
  std::uint64_t state;
  double uniform() {  // (0, 1)
    state = splitmix64(state);
    return (double(state >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }
  // Box-Muller: two independent standard normals.
  std::pair<double, double> normals() {
    const double r = std::sqrt(-2.0 * std::log(uniform())), t = 2.0 * kPi * uniform();
    return {r * std::cos(t), r * std::sin(t)};
  }
};

constexpr int kNoHit = -2;         // brdf_index_ of a pixel whose ray misses the sample plane
constexpr int kForwardLut = 8192;  // entries of the forward response table
// The diffuse background's integrand is smooth in the tube angle: few nodes do.
constexpr int kBackgroundNodes = 4;

double now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

}  // namespace

VirtualLabSettings VirtualLabSettings::from_json(const json& j, const std::filesystem::path& rig_dir,
                                                 const std::string& where) {
  VirtualLabSettings s;
  const std::string vw = where + ": virtual";
  if (!j.is_object() || j.empty()) throw Error(where + ": the virtual camera needs a 'virtual' section in the rig");
  std::filesystem::path inks = json_util::get_string(j, "inks", vw);
  s.inks = inks.is_relative() ? rig_dir / inks : inks;
  if (j.contains("sensitivity")) s.sensitivity = json_util::get_number(j, "sensitivity", vw, 1e-12, 1e12);
  if (j.contains("full_well_e")) s.full_well_e = json_util::get_number(j, "full_well_e", vw, 10.0, 1e8);
  if (j.contains("read_noise_e")) s.read_noise_e = json_util::get_number(j, "read_noise_e", vw, 0.0, 1e4);
  if (j.contains("max_offset_mm")) s.max_offset_mm = json_util::get_number(j, "max_offset_mm", vw, 0.0, 100.0);
  if (j.contains("max_rotation_rad")) s.max_rotation_rad = json_util::get_number(j, "max_rotation_rad", vw, 0.0, 0.5);
  if (j.contains("background")) {
    const double b = json_util::get_number(j, "background", vw, 0.0, 1.0);
    s.background = Rgb::Constant(b);
  }
  if (j.contains("nodes_per_side")) s.nodes_per_side = int(json_util::get_integer(j, "nodes_per_side", vw, 1, 64));
  return s;
}

VirtualLab::VirtualLab(const Rig& rig, const CameraResponse& response, const charts::InkChart& chart,
                       const VirtualInkSet& inks, const VirtualLabSettings& settings, std::uint64_t seed)
    : rig_(rig), settings_(settings), sensor_(rig.camera, response, settings, seed) {
  if (inks.channels() != chart.options.inks.channels)
    throw Error("virtual lab: the virtual ink set's channels do not match the chart's ink set");
  Rng rng{splitmix64(seed ^ 0x6d69737074616365ull)};
  offset_mm_ = {settings.max_offset_mm * (2 * rng.uniform() - 1), settings.max_offset_mm * (2 * rng.uniform() - 1)};
  rotation_rad_ = settings.max_rotation_rad * (2 * rng.uniform() - 1);

  const CameraModel& cam = rig.camera;
  const std::size_t n = std::size_t(cam.width) * cam.height;
  const std::vector<Vec3> rays = pixel_rays(cam, rig.pose);

  const charts::InkImage coverage = charts::render_ink_image(chart);
  const double pitch = chart.pixel_mm();
  const Vec3 c = rig.pose.centre();
  const double cr = std::cos(-rotation_rad_), sr = std::sin(-rotation_rad_);
  std::map<std::string, int> index_of;  // coverage bytes -> BRDF
  points_.resize(n);
  views_.resize(n);
  chart_points_.resize(n);
  brdf_index_.assign(n, -1);
  std::vector<std::uint8_t> tuple(coverage.channels.size());
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& dir = rays[i];
    if (dir.z() >= 0.0) {  // above the horizon: sees nothing
      brdf_index_[i] = kNoHit;
      continue;
    }
    const Vec3 p = c + (-c.z() / dir.z()) * dir;
    points_[i] = p;
    views_[i] = (c - p).normalized();
    const Eigen::Vector2d rel = p.head<2>() - offset_mm_;
    const Eigen::Vector2d q(cr * rel.x() - sr * rel.y(), sr * rel.x() + cr * rel.y());
    chart_points_[i] = q;
    const int px = int(std::floor(q.x() / pitch)), py = int(std::floor(chart.height_px - q.y() / pitch));
    if (px < 0 || py < 0 || px >= chart.width_px || py >= chart.height_px) continue;
    for (std::size_t ch = 0; ch < tuple.size(); ++ch) tuple[ch] = coverage.coverage.at(px, py, int(ch));
    auto [it, inserted] = index_of.try_emplace(std::string(tuple.begin(), tuple.end()), int(brdfs_.size()));
    if (inserted) brdfs_.push_back(inks.brdf(tuple));
    brdf_index_[i] = it->second;
  }
}

ImageF VirtualLab::render_radiance(const Vec3& position_mm) const {
  const int w = rig_.camera.width, h = rig_.camera.height;
  ImageF out(w, h, 3);
  const Lambertian background{settings_.background};
  tbb::parallel_for(0, h, [&](int y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = std::size_t(y) * w + x;
      const int b = brdf_index_[i];
      if (b == kNoHit) continue;
      const Rgb l = b >= 0 ? linear_light_radiance(brdfs_[b], brdfs_[b].alpha, points_[i], views_[i], rig_.light,
                                                   position_mm, settings_.nodes_per_side)
                           : linear_light_radiance(background, 1.0, points_[i], views_[i], rig_.light, position_mm,
                                                   kBackgroundNodes);
      for (int c = 0; c < 3; ++c) out.at(x, y, c) = float(l[c]);
    }
  });
  return out;
}

VirtualSensor::VirtualSensor(const CameraModel& camera, const CameraResponse& response,
                             const VirtualLabSettings& settings, std::uint64_t seed)
    : camera_(camera), settings_(settings), seed_(seed) {
  vignetting_.resize(std::size_t(camera.width) * camera.height);
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      const double u = (x - camera.cx) / camera.fx, v = (y - camera.cy) / camera.fy, r2 = u * u + v * v;
      vignetting_[std::size_t(y) * camera.width + x] =
          float(std::max(0.0, 1.0 + camera.vignetting[0] * r2 + camera.vignetting[1] * r2 * r2));
    }
  // Forward response: sensor fraction of full well -> raw fraction, by
  // inverting the (increasing) inverse-response table; values the response
  // cannot reach clip at full scale. Tabulated in x^(1/4), where gamma-like
  // responses, steep near black, are smooth.
  for (int ch = 0; ch < 3; ++ch) {
    auto& f = forward_response_[ch];
    f.resize(kForwardLut);
    for (int k = 0; k < kForwardLut; ++k) {
      const double x = std::pow(double(k) / (kForwardLut - 1), 4.0);
      if (response.exposure(ch, 1.0) <= x) {
        f[k] = 1.0;
        continue;
      }
      double lo = 0.0, hi = 1.0;
      for (int it = 0; it < 50; ++it) {
        const double mid = 0.5 * (lo + hi);
        (response.exposure(ch, mid) < x ? lo : hi) = mid;
      }
      f[k] = 0.5 * (lo + hi);
    }
  }
}

RawFrame VirtualSensor::expose(const ImageF& radiance, double exposure_s, std::uint64_t key) const {
  const int w = radiance.width, h = radiance.height;
  if (w != camera_.width || h != camera_.height || radiance.channels != 3)
    throw Error("virtual sensor: the radiance image does not match the camera");
  RawFrame f;
  f.bit_depth = camera_.bit_depth;
  f.exposure_s = exposure_s;
  f.timestamp_s = now_s();
  f.pixels = Image<std::uint16_t>(w, h, 3);
  const double max = f.max_value(), fw = settings_.full_well_e;
  tbb::parallel_for(0, h, [&](int y) {
    Rng rng{splitmix64(seed_ ^ splitmix64(key * 0x100000001B3ull + std::uint64_t(y)))};
    for (int x = 0; x < w; ++x) {
      const double v = vignetting_[std::size_t(y) * w + x] * settings_.sensitivity * exposure_s;
      for (int c = 0; c < 3; ++c) {
        const double e = std::max(0.0, double(radiance.at(x, y, c))) * v * fw;
        const auto [shot, read] = rng.normals();
        const double noisy = e + std::sqrt(e) * shot + settings_.read_noise_e * read;
        const double nx = std::clamp(noisy / fw, 0.0, 1.0);
        const auto& lut = forward_response_[c];
        const double p = std::sqrt(std::sqrt(nx)) * double(lut.size() - 1);
        const std::size_t i0 = std::min(std::size_t(p), lut.size() - 2);
        const double z = lut[i0] + (p - double(i0)) * (lut[i0 + 1] - lut[i0]);
        f.pixels.at(x, y, c) = std::uint16_t(std::lround(std::clamp(z, 0.0, 1.0) * max));
      }
    }
  });
  return f;
}

json VirtualLab::truth() const {
  return {{"chart_offset_mm", {offset_mm_.x(), offset_mm_.y()}},
          {"chart_rotation_rad", rotation_rad_},
          {"sensitivity", settings_.sensitivity},
          {"meaning",
           "world = R(rotation) chart + offset in the sample plane; frame value = radiance * sensitivity * "
           "vignetting"}};
}

Eigen::Vector2d VirtualLab::chart_point(int x, int y) const {
  return chart_points_[std::size_t(y) * rig_.camera.width + x];
}

VirtualCamera::VirtualCamera(std::shared_ptr<const VirtualLab> lab) : lab_(std::move(lab)) {}

json VirtualCamera::settings() const {
  return {{"backend", "virtual"},
          {"exposure_s", exposure_s_},
          {"bit_depth", lab_->rig().camera.bit_depth},
          {"width", lab_->rig().camera.width},
          {"height", lab_->rig().camera.height}};
}

void VirtualCamera::on_move(std::size_t step, const Vec3& position_mm) {
  step_ = step;
  position_ = position_mm;
  have_radiance_ = false;
  shots_at_step_ = 0;
}

RawFrame VirtualCamera::capture() {
  if (!have_radiance_) {
    radiance_ = lab_->render_radiance(position_);
    have_radiance_ = true;
  }
  return lab_->expose(radiance_, exposure_s_, std::uint64_t(step_) * 64 + std::uint64_t(shots_at_step_++));
}

}  // namespace biscale::capture

namespace biscale::capture {

VirtualRig make_virtual_rig(const Rig& rig, const charts::InkChart& chart, std::uint64_t seed,
                            const std::string& where) {
  VirtualRig v{load_response(rig.camera.response, rig.directory, where + ": camera: response"),
               VirtualLabSettings::from_json(rig.virtual_lab, rig.directory, where), nullptr, nullptr, nullptr};
  v.lab = std::make_shared<VirtualLab>(rig, v.response, chart, VirtualInkSet::read(v.settings.inks), v.settings, seed);
  v.camera = std::make_unique<VirtualCamera>(v.lab);
  v.stage = std::make_unique<VirtualLightStage>(*v.camera);
  return v;
}

}  // namespace biscale::capture
