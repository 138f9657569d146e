#include "biscale/charts/chart_detection.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "biscale/core/error.hpp"

namespace biscale::charts {
ChartDetection detect_chart(const ImageF& image, const InkChart& chart, const std::string& where) {
  if (chart.fiducials.empty())
    throw Error(where + ": the chart was made without fiducials; it cannot be found automatically");
  if (image.width < 16 || image.height < 16) throw Error(where + ": image too small to hold a chart");
  ImageU8 grey8 = detector_grey(image);
  const cv::Mat grey(grey8.height, grey8.width, CV_8UC1, grey8.data.data());
  const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(grey, dict, corners, ids, params);
  // Subpixel corners with a window matched to the marker's modules: a window
  // wider than half a module reaches the inner bit edges and biases the corner
  // by pixels on small markers.
  for (auto& c : corners) {
    const double side =
        0.25 * (cv::norm(c[1] - c[0]) + cv::norm(c[2] - c[1]) + cv::norm(c[3] - c[2]) + cv::norm(c[0] - c[3]));
    const int win = std::clamp(int(side / 12.0), 2, 5);
    cv::cornerSubPix(grey, c, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 0.01));
  }

  ChartDetection d;
  std::vector<cv::Point2d> mm, px;
  for (const Fiducial& f : chart.fiducials) {
    const auto it = std::find(ids.begin(), ids.end(), f.id);
    if (it == ids.end()) {
      d.missing_ids.push_back(f.id);
      continue;
    }
    d.found_ids.push_back(f.id);
    const auto& c = corners[std::size_t(it - ids.begin())];
    for (int k = 0; k < 4; ++k) {
      mm.emplace_back(f.corners_mm[k].x(), f.corners_mm[k].y());
      // OpenCV puts pixel centres at integers; ours are at +0.5.
      px.emplace_back(c[k].x + 0.5, c[k].y + 0.5);
    }
  }
  if (d.found_ids.size() < 2) {
    std::string missing;
    for (int id : d.missing_ids) missing += (missing.empty() ? "" : ", ") + std::to_string(id);
    throw Error(where + ": found " + std::to_string(d.found_ids.size()) + " of the chart's " +
                std::to_string(chart.fiducials.size()) + " fiducial markers (missing ids " + missing +
                "); at least 2 are needed. Is the whole chart in view and in focus?");
  }
  const cv::Mat h = cv::findHomography(mm, px, 0);
  if (h.empty()) throw Error(where + ": the fiducial corners do not determine a homography (degenerate view)");
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) d.mm_to_image(r, c) = h.at<double>(r, c);
  double sum = 0.0;
  for (std::size_t k = 0; k < mm.size(); ++k)
    sum += (d.project({mm[k].x, mm[k].y}) - Eigen::Vector2d(px[k].x, px[k].y)).squaredNorm();
  d.rms_residual_px = std::sqrt(sum / double(mm.size()));
  for (std::size_t k = 0; k < mm.size(); ++k) {
    d.corners_mm.emplace_back(mm[k].x, mm[k].y);
    d.corners_px.emplace_back(px[k].x, px[k].y);
  }
  return d;
}

}  // namespace biscale::charts
