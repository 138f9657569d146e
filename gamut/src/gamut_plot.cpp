#include "biscale/gamut/gamut_plot.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "biscale/core/brdf.hpp"
#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"

namespace biscale::gamut {
namespace {

// Drawing happens in 8-bit display (sRGB) values; the result is returned in
// linear light like every image of the core.
ImageF to_linear(const cv::Mat& bgr) {
  ImageU8 rgb(bgr.cols, bgr.rows, 3);
  cv::Mat view(rgb.height, rgb.width, CV_8UC3, rgb.data.data());
  cv::cvtColor(bgr, view, cv::COLOR_BGR2RGB);
  return srgb8_to_linear(rgb);
}

cv::Scalar display_colour(const Rgb& linear) {
  const Rgb c = linear / std::max(linear.maxCoeff(), 1e-6);  // hue and saturation, full brightness
  return {255 * linear_to_srgb(c[2]), 255 * linear_to_srgb(c[1]), 255 * linear_to_srgb(c[0])};
}

struct GamutPoint {
  double roughness, albedo;
  Rgb diffuse;
};

GamutPoint point_of(const std::vector<CookTorrance>& basis, const Eigen::VectorXd& w) {
  double spec = 0.0, rough = 0.0;
  Rgb diffuse = Rgb::Zero();
  for (std::size_t m = 0; m < basis.size(); ++m) {
    const double s = w[Eigen::Index(m)] * basis[m].ks.mean() * basis[m].f0;
    spec += s;
    rough += s * basis[m].alpha;
    diffuse += w[Eigen::Index(m)] * basis[m].kd;
  }
  return {spec > 0.0 ? rough / spec : 0.0, spec, diffuse};
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
}

}  // namespace

ImageF plot_isotropic_gamut(const Gamut& gamut, int width, int height) {
  const auto& basis = gamut.data().basis;
  std::vector<GamutPoint> lut, measured;
  for (Eigen::Index k = 0; k < gamut.lookup_weights().rows(); ++k)
    lut.push_back(point_of(basis, gamut.lookup_weights().row(k).transpose()));
  for (Eigen::Index k = 0; k < gamut.data().measured_weights.rows(); ++k)
    measured.push_back(point_of(basis, gamut.data().measured_weights.row(k).transpose()));
  double max_rough = 0.05, max_albedo = 0.05;
  for (const auto& p : lut) {
    max_rough = std::max(max_rough, p.roughness);
    max_albedo = std::max(max_albedo, p.albedo);
  }
  max_rough *= 1.1;
  max_albedo *= 1.1;

  cv::Mat img(height, width, CV_8UC3, cv::Scalar(245, 245, 245));
  const int left = 70, right = 20, top = 40, bottom = 55;
  const auto to_px = [&](double r, double a) {
    return cv::Point(left + int(std::lround((width - left - right) * r / max_rough)),
                     height - bottom - int(std::lround((height - top - bottom) * a / max_albedo)));
  };
  cv::rectangle(img, to_px(0, 0), to_px(max_rough, max_albedo), cv::Scalar(255, 255, 255), cv::FILLED);
  for (int t = 0; t <= 5; ++t) {
    const double r = max_rough * t / 5, a = max_albedo * t / 5;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", r);
    cv::line(img, to_px(r, 0), to_px(r, max_albedo), cv::Scalar(225, 225, 225));
    text(img, buf, to_px(r, 0) + cv::Point(-18, 20));
    std::snprintf(buf, sizeof buf, "%.3f", a);
    cv::line(img, to_px(0, a), to_px(max_rough, a), cv::Scalar(225, 225, 225));
    text(img, buf, to_px(0, a) + cv::Point(-62, 5));
  }
  cv::rectangle(img, to_px(0, 0), to_px(max_rough, max_albedo), cv::Scalar(80, 80, 80));
  for (const auto& p : lut) cv::circle(img, to_px(p.roughness, p.albedo), 1, display_colour(p.diffuse), cv::FILLED);
  for (const auto& p : measured) {
    cv::circle(img, to_px(p.roughness, p.albedo), 3, display_colour(p.diffuse), cv::FILLED, cv::LINE_AA);
    cv::circle(img, to_px(p.roughness, p.albedo), 3, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  }
  text(img, "specular roughness (Beckmann alpha, albedo-weighted)", cv::Point(width / 2 - 190, height - 12), 0.5);
  text(img, "specular albedo (ks f0)", cv::Point(8, 24), 0.5);
  char title[128];
  std::snprintf(title, sizeof title, "isotropic gamut: %zu printable samples (dots), %zu measured (rings)",
                gamut.lookup().size(), measured.size());
  int baseline = 0;
  const cv::Size title_size = cv::getTextSize(title, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &baseline);
  text(img, title, cv::Point(width - right - title_size.width, 24), 0.5);
  return to_linear(img);
}

ImageF plot_basis_sizes(const Gamut& gamut, int width, int height) {
  const GamutData& d = gamut.data();
  const auto& curve = d.fit.size_curve;
  if (curve.empty() || !d.options.basis.size_rule)
    throw Error("gamut: N_m was fixed when this gamut was built (gamut build --terms N); it has no basis-size curve");
  const BasisSizeRule& rule = *d.options.basis.size_rule;
  double top_error = rule.enough;
  for (const BasisSizePoint& p : curve) top_error = std::max(top_error, p.max_error);
  top_error *= 1.1;
  const int lo = curve.front().terms, hi = std::max(curve.back().terms, lo + 1);
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(245, 245, 245));
  const int left = 70, right = 170, top = 40, bottom = 55;
  const auto to_px = [&](double terms, double error) {
    return cv::Point(left + int(std::lround((width - left - right) * (terms - lo) / (hi - lo))),
                     height - bottom - int(std::lround((height - top - bottom) * error / top_error)));
  };
  cv::rectangle(img, to_px(lo, 0), to_px(hi, top_error), cv::Scalar(255, 255, 255), cv::FILLED);
  for (int t = 0; t <= 5; ++t) {
    const double e = top_error * t / 5;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f%%", 100 * e);
    cv::line(img, to_px(lo, e), to_px(hi, e), cv::Scalar(225, 225, 225));
    text(img, buf, to_px(lo, e) + cv::Point(-58, 5));
  }
  for (int n = lo; n <= hi; ++n) text(img, std::to_string(n), to_px(n, 0) + cv::Point(-6, 20));
  cv::rectangle(img, to_px(lo, 0), to_px(hi, top_error), cv::Scalar(80, 80, 80));
  cv::line(img, to_px(lo, rule.enough), to_px(hi, rule.enough), cv::Scalar(60, 60, 200), 1, cv::LINE_AA);
  text(img, "threshold", to_px(hi, rule.enough) + cv::Point(6, 5));
  const struct {
    double BasisSizePoint::*field;
    cv::Scalar colour;
    const char* name;
  } series[] = {{&BasisSizePoint::mean_error, cv::Scalar(160, 90, 20), "mean"},
                {&BasisSizePoint::p95_error, cv::Scalar(40, 150, 40), "95th percentile"},
                {&BasisSizePoint::max_error, cv::Scalar(30, 30, 30), "max"}};
  for (std::size_t s = 0; s < std::size(series); ++s) {
    for (std::size_t k = 0; k < curve.size(); ++k) {
      const cv::Point p = to_px(curve[k].terms, curve[k].*series[s].field);
      if (k > 0)
        cv::line(img, to_px(curve[k - 1].terms, curve[k - 1].*series[s].field), p, series[s].colour, 2, cv::LINE_AA);
      cv::circle(img, p, 3, series[s].colour, cv::FILLED, cv::LINE_AA);
    }
    const cv::Point key(width - right + 16, top + 40 + 22 * int(s));
    cv::line(img, key, key + cv::Point(24, 0), series[s].colour, 2, cv::LINE_AA);
    text(img, series[s].name, key + cv::Point(30, 5));
  }
  const int chosen = int(d.basis.size());
  cv::line(img, to_px(chosen, 0), to_px(chosen, top_error), cv::Scalar(60, 60, 200), 1, cv::LINE_AA);
  text(img, "chosen", to_px(chosen, top_error) + cv::Point(-58, 16));  // left of its line, inside the plot
  text(img, "basis BRDFs N_m", cv::Point(left + (width - left - right) / 2 - 60, height - 12), 0.5);
  text(img, "fit error (relative, per measured combination)", cv::Point(8, 24), 0.5);
  return to_linear(img);
}

ImageF plot_basis(const Gamut& gamut, int cell) {
  const auto& basis = gamut.data().basis;
  const int label = 24;
  ImageF out(cell * int(basis.size()), cell + label, 3, 0.0f);
  const Vec3 wo = from_spherical(kPi / 6, 0.0);
  for (std::size_t m = 0; m < basis.size(); ++m) {
    const Brdf b(basis[m]);
    const ImageF s = render_slice([&](const Vec3& wi, const Vec3& v) { return b.eval_cosine(wi, v); }, wo, cell);
    const double exposure = auto_exposure(s);
    for (int y = 0; y < cell; ++y)
      for (int x = 0; x < cell; ++x)
        for (int c = 0; c < 3; ++c) out.at(int(m) * cell + x, label + y, c) = float(s.at(x, y, c) * exposure);
  }
  // Labels, drawn over the linear image through a display-space overlay.
  cv::Mat overlay(out.height, out.width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (std::size_t m = 0; m < basis.size(); ++m) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%zu: alpha %.3f", m + 1, basis[m].alpha);
    cv::putText(overlay, buf, cv::Point(int(m) * cell + 6, 17), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  const ImageF labels = to_linear(overlay(cv::Rect(0, 0, out.width, label)));
  std::copy(labels.data.begin(), labels.data.end(), out.data.begin());
  return out;
}

}  // namespace biscale::gamut
