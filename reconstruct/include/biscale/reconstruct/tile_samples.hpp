#pragma once
// Measurement geometry of a registered session (reconstruction step 2): for
// every tile's measurement interior, the camera pixels that see it, each with
// its point on the sample, the direction towards the camera and its relative
// illumination; and the light segment at every frame.
#include <vector>

#include "biscale/reconstruct/registration.hpp"

namespace biscale::reconstruct {

struct PixelSample {
  int x = 0, y = 0;          ///< camera pixel
  Eigen::Vector2d chart_mm;  ///< where its centre's ray meets the chart
  Vec3 world_mm;             ///< the same point in the rig's world frame
  Vec3 view;                 ///< unit direction towards the camera (world)
  double vignetting = 1.0;   ///< the rig's relative illumination at this pixel
};

struct TileSamples {
  int tile = 0;  ///< index into InkChart::tiles
  std::vector<PixelSample> pixels;
};

/// The pixels whose centres see each tile's interior (tiles in chart order;
/// a tile out of view has none).
std::vector<TileSamples> tile_samples(const capture::Rig& rig, const charts::InkChart& chart, const ChartPose& pose);

/// Per tile, whether its registration cannot be trusted: three times the
/// registration's position error (ChartPose::position_error_px) reaches past
/// the tile's inset, so its interior pixels may see a neighbour, or it has
/// under half the pixels its interior should cover at the chart's median
/// scale (partly out of view).
std::vector<bool> poorly_registered(const charts::InkChart& chart, const std::vector<TileSamples>& samples,
                                    double position_error_px);

struct LightSegment {
  Vec3 a, b;  ///< the tube's end points, world millimetres
};
LightSegment light_segment(const capture::Rig& rig, std::size_t frame);

}  // namespace biscale::reconstruct
