#include "biscale/reconstruct/tile_samples.hpp"

#include <algorithm>
#include <cmath>

#include "biscale/core/error.hpp"

namespace biscale::reconstruct {

std::vector<TileSamples> tile_samples(const capture::Rig& rig, const charts::InkChart& chart, const ChartPose& pose) {
  const capture::CameraModel& cam = rig.camera;
  const std::vector<Vec3> rays = capture::pixel_rays(cam, rig.pose);
  const Vec3 centre = rig.pose.centre();
  // The chart plane in world coordinates: through the chart's origin, normal
  // to its third axis.
  const Vec3 n = pose.chart_to_world_rotation.col(2), o = pose.chart_to_world_translation;
  const Mat3 world_to_chart = pose.chart_to_world_rotation.transpose();
  // Interior of each chart pixel cell: tile index, or -1.
  std::vector<int> cell(std::size_t(chart.width_px) * chart.height_px, -1);
  for (std::size_t t = 0; t < chart.tiles.size(); ++t) {
    const charts::PixelRect& r = chart.tiles[t].interior;
    for (int y = r.y; y < r.y + r.height; ++y)
      for (int x = r.x; x < r.x + r.width; ++x) cell[std::size_t(y) * chart.width_px + x] = int(t);
  }
  std::vector<TileSamples> tiles(chart.tiles.size());
  for (std::size_t t = 0; t < tiles.size(); ++t) tiles[t].tile = int(t);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Vec3& d = rays[std::size_t(y) * cam.width + x];
      const double denom = d.dot(n);
      if (std::abs(denom) < 1e-12) continue;
      const double s = (o - centre).dot(n) / denom;
      if (s <= 0.0) continue;
      const Vec3 p = centre + s * d;
      const Vec3 q = world_to_chart * (p - o);
      const Eigen::Vector2d mm(q.x(), q.y());
      const Eigen::Vector2d px = chart.to_px(mm);
      const int cx = int(std::floor(px.x())), cy = int(std::floor(px.y()));
      if (cx < 0 || cy < 0 || cx >= chart.width_px || cy >= chart.height_px) continue;
      const int t = cell[std::size_t(cy) * chart.width_px + cx];
      if (t < 0) continue;
      const double u = (x - cam.cx) / cam.fx, v = (y - cam.cy) / cam.fy, r2 = u * u + v * v;
      PixelSample sample{
          x, y, mm, p, (centre - p).normalized(), 1.0 + cam.vignetting[0] * r2 + cam.vignetting[1] * r2 * r2};
      tiles[std::size_t(t)].pixels.push_back(sample);
    }
  return tiles;
}

std::vector<bool> poorly_registered(const charts::InkChart& chart, const std::vector<TileSamples>& samples,
                                    double position_error_px) {
  // Camera pixels per chart pixel, from the tiles' pixel counts.
  std::vector<double> scales;
  for (const TileSamples& s : samples) {
    const charts::PixelRect& r = chart.tiles[std::size_t(s.tile)].interior;
    if (!s.pixels.empty()) scales.push_back(std::sqrt(double(s.pixels.size()) / double(r.width * r.height)));
  }
  std::vector<bool> poor(samples.size(), true);
  if (scales.empty()) return poor;
  std::nth_element(scales.begin(), scales.begin() + std::ptrdiff_t(scales.size() / 2), scales.end());
  const double scale = scales[scales.size() / 2];
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const charts::ChartTile& t = chart.tiles[std::size_t(samples[k].tile)];
    const double expected = scale * scale * t.interior.width * t.interior.height;
    const double inset_px = scale * std::min(t.interior.x - t.rect.x, t.interior.y - t.rect.y);
    poor[k] = double(samples[k].pixels.size()) < 0.5 * expected || 3.0 * position_error_px > inset_px;
  }
  return poor;
}

LightSegment light_segment(const capture::Rig& rig, std::size_t frame) {
  if (frame >= rig.positions.size())
    throw Error("light segment: frame " + std::to_string(frame) + " is past the rig's " +
                std::to_string(rig.positions.size()) + " positions");
  const Vec3 half = 0.5 * rig.light.length_mm * rig.light.axis;
  return {rig.positions[frame] - half, rig.positions[frame] + half};
}

}  // namespace biscale::reconstruct
