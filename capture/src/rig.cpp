#include "biscale/capture/rig.hpp"

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

using nlohmann::json;

namespace biscale::capture {
namespace {

constexpr const char* kFormat = "biscale-rig";
constexpr int kVersion = 1;

Vec3 vec3(const json& obj, const std::string& key, const std::string& where, std::size_t n = 3) {
  const json& v = json_util::require(obj, key, where);
  if (!v.is_array() || v.size() != n || !std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number(); }))
    throw Error(where + ": field '" + key + "' must be an array of " + std::to_string(n) + " numbers");
  Vec3 out = Vec3::Zero();
  for (std::size_t k = 0; k < n; ++k) out[Eigen::Index(k)] = v[k].get<double>();
  if (!out.allFinite()) throw Error(where + ": field '" + key + "' has values that are not finite");
  return out;
}

json to_json(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

CameraPose CameraPose::look_at(const Vec3& position, const Vec3& target, const Vec3& up) {
  const Vec3 z = (target - position).normalized();
  const Vec3 y = -(up - up.dot(z) * z).normalized();
  const Vec3 x = y.cross(z);
  CameraPose p;
  p.rotation.row(0) = x.transpose();
  p.rotation.row(1) = y.transpose();
  p.rotation.row(2) = z.transpose();
  p.translation = -p.rotation * position;
  return p;
}

std::vector<Vec3> pixel_rays(const CameraModel& cam, const CameraPose& pose) {
  std::vector<cv::Point2d> pixels;
  pixels.reserve(std::size_t(cam.width) * cam.height);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) pixels.emplace_back(x, y);
  const cv::Matx33d k(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  const cv::Vec<double, 5> dist(cam.distortion[0], cam.distortion[1], cam.distortion[2], cam.distortion[3],
                                cam.distortion[4]);
  std::vector<cv::Point2d> normalized;
  cv::undistortPoints(pixels, normalized, k, dist, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));
  const Mat3 rt = pose.rotation.transpose();
  std::vector<Vec3> rays(normalized.size());
  for (std::size_t i = 0; i < rays.size(); ++i)
    rays[i] = (rt * Vec3(normalized[i].x, normalized[i].y, 1.0)).normalized();
  return rays;
}

void Rig::validate(const std::string& where) const {
  const CameraModel& c = camera;
  if (c.width < 16 || c.height < 16 || c.width > 16384 || c.height > 16384)
    throw Error(where + ": camera: image size " + std::to_string(c.width) + " x " + std::to_string(c.height) +
                " must be 16..16384 per side");
  if (!(c.fx > 0 && c.fy > 0) || !std::isfinite(c.fx) || !std::isfinite(c.fy))
    throw Error(where + ": camera: focal lengths fx, fy must be positive (pixels)");
  if (!(c.cx >= 0 && c.cx <= c.width && c.cy >= 0 && c.cy <= c.height))
    throw Error(where + ": camera: principal point (cx, cy) must lie inside the image");
  for (double d : c.distortion)
    if (!std::isfinite(d) || std::abs(d) > 10.0)
      throw Error(where + ": camera: distortion coefficients must be finite, |k| <= 10");
  if (c.bit_depth < 8 || c.bit_depth > 16) throw Error(where + ": camera: bit_depth must be 8..16");
  for (double v : c.vignetting)
    if (!std::isfinite(v) || std::abs(v) > 10.0)
      throw Error(where + ": camera: vignetting coefficients must be finite, |v| <= 10");
  const Mat3& r = pose.rotation;
  if ((r.transpose() * r - Mat3::Identity()).norm() > 1e-6 || r.determinant() < 0)
    throw Error(where + ": camera_pose: rotation must be a proper rotation matrix");
  const Vec3 centre = pose.centre();
  if (!(centre.z() > 0.0)) throw Error(where + ": camera_pose: the camera must be above the sample plane (z > 0)");
  if (!(r.row(2).z() < 0.0)) throw Error(where + ": camera_pose: the camera must look down at the sample plane");
  const LinearLight& l = light;
  if (!(l.length_mm > 0) || !(l.diameter_mm > 0) || l.diameter_mm >= l.length_mm)
    throw Error(where + ": light: length_mm and diameter_mm must be positive, the diameter smaller than the length");
  if (!(l.height_mm > 0)) throw Error(where + ": light: height_mm must be positive");
  if (!l.radiance.allFinite() || (l.radiance < 0).any() || !(l.radiance > 0).any())
    throw Error(where + ": light: radiance must be non-negative and not all zero");
  if (std::abs(l.axis.norm() - 1.0) > 1e-6 || std::abs(l.axis.z()) > 1e-6)
    throw Error(where + ": light: axis must be a unit vector parallel to the sample plane (z = 0)");
  if (positions.empty() || positions.size() > 100000)
    throw Error(where + ": trajectory: needs 1..100000 positions, has " + std::to_string(positions.size()));
  for (const Vec3& p : positions)
    if (!p.allFinite() || std::abs(p.z() - l.height_mm) > 1e-9)
      throw Error(where + ": trajectory: positions must be finite and at the light's height");
  if (exposures_s.empty() || exposures_s.size() > 16) throw Error(where + ": exposures_s: needs 1..16 exposures");
  for (std::size_t k = 0; k < exposures_s.size(); ++k)
    if (!(exposures_s[k] > 0) || !std::isfinite(exposures_s[k]) || (k && exposures_s[k] <= exposures_s[k - 1]))
      throw Error(where + ": exposures_s: exposures must be positive and strictly increasing");
}

Rig rig_from_json(const json& j, const std::string& where) {
  json_util::require_format(j, kFormat, kVersion, where);
  Rig rig;
  const std::string cw = where + ": camera";
  const json& c = json_util::require(j, "camera", where);
  rig.camera.width = int(json_util::get_integer(c, "width", cw, 16, 16384));
  rig.camera.height = int(json_util::get_integer(c, "height", cw, 16, 16384));
  rig.camera.fx = json_util::get_number(c, "fx", cw, 1e-6, 1e7);
  rig.camera.fy = json_util::get_number(c, "fy", cw, 1e-6, 1e7);
  rig.camera.cx = json_util::get_number(c, "cx", cw, -1e7, 1e7);
  rig.camera.cy = json_util::get_number(c, "cy", cw, -1e7, 1e7);
  if (c.contains("distortion")) {
    const json& d = c["distortion"];
    if (!d.is_array() || d.size() != 5) throw Error(cw + ": field 'distortion' must be [k1, k2, p1, p2, k3]");
    for (int k = 0; k < 5; ++k) rig.camera.distortion[k] = d[k].get<double>();
  }
  if (c.contains("bit_depth")) rig.camera.bit_depth = int(json_util::get_integer(c, "bit_depth", cw, 8, 16));
  if (c.contains("response")) rig.camera.response = c["response"];
  if (c.contains("calibration")) rig.camera.calibration = c["calibration"];
  if (c.contains("vignetting")) {
    const Vec3 v = vec3(c, "vignetting", cw, 2);
    rig.camera.vignetting = {v.x(), v.y()};
  }
  const std::string pw = where + ": camera_pose";
  const json& p = json_util::require(j, "camera_pose", where);
  if (p.contains("look_at_mm")) {
    rig.pose = CameraPose::look_at(vec3(p, "position_mm", pw), vec3(p, "look_at_mm", pw),
                                   p.contains("up") ? vec3(p, "up", pw) : Vec3::UnitY());
  } else {
    const json& r = json_util::require(p, "rotation", pw);
    if (!r.is_array() || r.size() != 3) throw Error(pw + ": field 'rotation' must be a 3 x 3 array of rows");
    for (int row = 0; row < 3; ++row) {
      if (!r[row].is_array() || r[row].size() != 3)
        throw Error(pw + ": field 'rotation' must be a 3 x 3 array of rows");
      for (int col = 0; col < 3; ++col) rig.pose.rotation(row, col) = r[row][col].get<double>();
    }
    rig.pose.translation = vec3(p, "translation_mm", pw);
  }
  const std::string lw = where + ": light";
  const json& l = json_util::require(j, "light", where);
  rig.light.length_mm = json_util::get_number(l, "length_mm", lw, 1e-6, 1e6);
  rig.light.diameter_mm = json_util::get_number(l, "diameter_mm", lw, 1e-6, 1e6);
  rig.light.height_mm = json_util::get_number(l, "height_mm", lw, 1e-6, 1e6);
  rig.light.radiance = vec3(l, "radiance", lw).array();
  rig.light.axis = vec3(l, "axis", lw);
  const std::string tw = where + ": trajectory";
  const json& t = json_util::require(j, "trajectory", where);
  if (t.contains("positions_mm")) {
    for (const json& q : t["positions_mm"]) {
      if (!q.is_array() || q.size() != 2) throw Error(tw + ": positions_mm entries must be [x, y]");
      rig.positions.emplace_back(q[0].get<double>(), q[1].get<double>(), rig.light.height_mm);
    }
  } else {
    const Vec3 a = vec3(t, "start_mm", tw, 2), b = vec3(t, "end_mm", tw, 2);
    const int steps = int(json_util::get_integer(t, "steps", tw, 1, 100000));
    for (int k = 0; k < steps; ++k) {
      const double f = steps == 1 ? 0.0 : double(k) / (steps - 1);
      const Vec3 q = a + f * (b - a);
      rig.positions.emplace_back(q.x(), q.y(), rig.light.height_mm);
    }
  }
  const json& e = json_util::require(j, "exposures_s", where);
  if (!e.is_array()) throw Error(where + ": field 'exposures_s' must be an array of seconds");
  for (const json& x : e) {
    if (!x.is_number()) throw Error(where + ": field 'exposures_s' must be an array of seconds");
    rig.exposures_s.push_back(x.get<double>());
  }
  if (j.contains("virtual")) rig.virtual_lab = j["virtual"];
  rig.validate(where);
  return rig;
}

Rig read_rig(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw Error(path.string() + ": file not found");
  try {
    Rig rig = rig_from_json(json_util::parse_file(path), path.string());
    rig.directory = path.parent_path();
    return rig;
  } catch (const json::exception& e) {
    throw Error(path.string() + ": malformed field (" + e.what() + ")");
  }
}

json rig_to_json(const Rig& rig) {
  const CameraModel& c = rig.camera;
  json rot = json::array();
  for (int r = 0; r < 3; ++r)
    rot.push_back({rig.pose.rotation(r, 0), rig.pose.rotation(r, 1), rig.pose.rotation(r, 2)});
  json positions = json::array();
  for (const Vec3& p : rig.positions) positions.push_back({p.x(), p.y()});
  json j = {{"format", kFormat},
            {"version", kVersion},
            {"camera",
             {{"width", c.width},
              {"height", c.height},
              {"fx", c.fx},
              {"fy", c.fy},
              {"cx", c.cx},
              {"cy", c.cy},
              {"distortion", c.distortion},
              {"bit_depth", c.bit_depth},
              {"vignetting", c.vignetting},
              {"response", c.response},
              {"calibration", c.calibration}}},
            {"camera_pose", {{"rotation", rot}, {"translation_mm", to_json(rig.pose.translation)}}},
            {"light",
             {{"length_mm", rig.light.length_mm},
              {"diameter_mm", rig.light.diameter_mm},
              {"height_mm", rig.light.height_mm},
              {"radiance", to_json(rig.light.radiance.matrix())},
              {"axis", to_json(rig.light.axis)}}},
            {"trajectory", {{"positions_mm", positions}}},
            {"exposures_s", rig.exposures_s}};
  if (!rig.virtual_lab.empty()) j["virtual"] = rig.virtual_lab;
  return j;
}

}  // namespace biscale::capture
