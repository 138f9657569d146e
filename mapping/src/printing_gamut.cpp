#include "biscale/mapping/printing_gamut.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "biscale/core/error.hpp"
#include "biscale/mapping/facet_weights.hpp"
#include "biscale/mapping/visibility.hpp"

namespace biscale::mapping {
namespace {

// The step of an evenly spaced, increasing axis (1 for a single value).
double axis_step(const std::vector<double>& axis, const char* name) {
  if (axis.empty()) throw Error(std::string("printing gamut: no ") + name + " values");
  if (axis.size() == 1) return 1.0;
  const double step = (axis.back() - axis.front()) / double(axis.size() - 1);
  for (std::size_t k = 1; k < axis.size(); ++k)
    if (!(step > 0.0) || std::abs(axis[k] - axis[k - 1] - step) > 1e-9 * std::max(1.0, step))
      throw Error(std::string("printing gamut: the ") + name + " values must increase evenly");
  return step;
}

}  // namespace

const char* to_string(PrintMode mode) {
  switch (mode) {
    case PrintMode::inks:
      return "inks";
    case PrintMode::heights:
      return "heights";
    case PrintMode::biscale:
      return "biscale";
  }
  return "unknown";
}

void PrintingGamutOptions::validate() const {
  axis_step(roughness, "roughness");
  axis_step(albedo, "albedo");
  for (double a : roughness)
    if (!(a >= 0.001 && a <= 2.0))
      throw Error("printing gamut: roughness " + std::to_string(a) + " is outside [0.001, 2]");
  if (!(f0 > 0.0 && f0 <= 1.0)) throw Error("printing gamut: f0 must be in (0, 1], not " + std::to_string(f0));
  if (!specular_colour.isFinite().all() || !(specular_colour > 0.0).all())
    throw Error("printing gamut: the specular colour's channels must be positive");
  // ks's largest channel is albedo / f0 times the colour's largest over its mean.
  const double peak = specular_colour.maxCoeff() / specular_colour.mean();
  for (double s : albedo)
    if (!(s >= 0.0 && s * peak <= f0))
      throw Error("printing gamut: specular albedo " + std::to_string(s) + " is outside [0, " +
                  std::to_string(f0 / peak) + "] (f0 over the colour's peak; ks would exceed 1)");
  if (!diffuse.isFinite().all() || (diffuse < 0.0).any() || (diffuse > 1.0).any())
    throw Error("printing gamut: the diffuse albedo must be in [0, 1]");
  if (!(bound > 0.0 && bound < 1.0)) throw Error("printing gamut: the error bound must be in (0, 1)");
  mapping.validate();
  printable.validate();
}

PrintingGamut printing_gamut(const gamut::Gamut& gamut, const PrintingGamutOptions& options,
                             const std::function<void(std::size_t, std::size_t)>& progress) {
  options.validate();
  const std::span<const CookTorrance> basis = gamut.data().basis;
  const MappingDomains domains(options.mapping);
  const VisibilityOptions exact{options.mapping.error_subdivisions};
  const std::size_t nr = options.roughness.size(), total = nr * options.albedo.size();
  PrintingGamut out;
  out.targets.resize(total);
  std::atomic<std::size_t> done{0};
  std::mutex report;
  tbb::parallel_for(std::size_t(0), total, [&](std::size_t t) {
    PrintingGamutTarget& r = out.targets[t];
    r.roughness = options.roughness[t % nr];
    r.albedo = options.albedo[t / nr];
    const Brdf brdf = CookTorrance{
        options.diffuse, Rgb(r.albedo / options.f0 * options.specular_colour / options.specular_colour.mean()),
        r.roughness, options.f0};
    const MappingTarget target = sample_target(brdf, domains);
    const auto equations = [&](const HeightField& field) {
      return weight_normal_equations(field, FacetVisibility(field, domains.error, exact), domains.error, basis,
                                     target.error);
    };
    // Inks alone: a flat patch, one ink combination.
    r.error[0] = one_ink_weights(equations(HeightField::flat(options.mapping.geometry)), gamut).error;
    // Heights alone: one BRDF on every facet while mapping, then one ink;
    // the flat patch is such a height field too, so the better.
    BrdfMappingOptions one = options.mapping;
    one.one_brdf = true;
    r.error[1] = std::min(one_ink_weights(equations(map_brdf(target, basis, one, domains).patch.field), gamut).error,
                          r.error[0]);
    // Bi-scale: heights and a BRDF per facet, then each facet's ink; the
    // patches of the other two modes are bi-scale patches too, so the best.
    const BrdfMappingResult mapped = map_brdf(target, basis, options.mapping, domains);
    r.error[2] = std::min({printable_weights(equations(mapped.patch.field), mapped.patch.weights.transpose().reshaped(),
                                             gamut, options.printable)
                               .error,
                           r.error[0], r.error[1]});
    const std::size_t d = ++done;
    if (progress) {
      const std::lock_guard lock(report);
      progress(d, total);
    }
  });
  const double cell = axis_step(options.roughness, "roughness") * axis_step(options.albedo, "albedo");
  for (const PrintingGamutTarget& r : out.targets)
    for (std::size_t m = 0; m < kPrintModes.size(); ++m)
      if (r.error[m] < options.bound) {
        ++out.reproduced[m];
        out.area[m] += cell;
      }
  return out;
}

namespace {

cv::Scalar class_colour(std::size_t c) {
  const auto& rgb = kPrintingGamutColours[c];
  return {double(rgb[0]), double(rgb[1]), double(rgb[2])};  // the canvas holds RGB
}
const std::array<const char*, 4> kClassNames{"inks alone", "heights alone (one ink)", "bi-scale only", "none"};

void put(cv::Mat& canvas, const std::string& s, cv::Point at, double scale, const cv::Scalar& colour) {
  cv::putText(canvas, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

cv::Size text_size(const std::string& s, double scale) {
  int baseline = 0;
  return cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
}

std::string printf_text(const char* format, double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

ImageF plot_printing_gamut(const PrintingGamut& gamut, const PrintingGamutOptions& options, int cell) {
  const int nr = int(options.roughness.size()), na = int(options.albedo.size());
  if (nr < 1 || na < 1 || gamut.targets.size() != std::size_t(nr) * std::size_t(na))
    throw Error("printing gamut: " + std::to_string(gamut.targets.size()) + " targets do not fill the options' " +
                std::to_string(nr) + " x " + std::to_string(na) + " grid");
  if (cell < 24) throw Error("printing gamut: a picture's cells need at least 24 pixels, not " + std::to_string(cell));
  const cv::Scalar ink(20, 20, 20);
  char summary[256];
  std::snprintf(
      summary, sizeof summary, "below %.0f%%: inks %d (area %.4f), heights %d (%.4f), bi-scale %d (%.4f)%s",
      100 * options.bound, gamut.reproduced[0], gamut.area[0], gamut.reproduced[1], gamut.area[1], gamut.reproduced[2],
      gamut.area[2],
      gamut.area[0] > 0.0 ? (", " + printf_text("%.2f", gamut.area[2] / gamut.area[0]) + "x the inks").c_str() : "");
  const int left = 78, right = 16, top = 62, bottom = 50;
  int legend_width = 0;
  for (const char* name : kClassNames) legend_width += 22 + text_size(name, 0.42).width + 18;
  const int width = std::max({left + nr * cell + right, 16 + text_size(summary, 0.45).width + 16, legend_width + 32});
  const std::string y_title = "specular albedo (mean of ks f0)";
  const cv::Size ys = text_size(y_title, 0.45);
  // Tall enough for the albedo axis' title, upright beside its values.
  const int height = top + std::max(na * cell, ys.width + 8) + bottom;
  // The cells, centred beside that title when it is the taller.
  const int plot_top = top + std::max(0, ys.width + 8 - na * cell) / 2;
  ImageU8 pixels(width, height, 3, 250);
  cv::Mat canvas(height, width, CV_8UC3, pixels.data.data());

  put(canvas, summary, cv::Point(16, 22), 0.45, ink);
  int x = 16;
  for (std::size_t c = 0; c < kClassNames.size(); ++c) {
    cv::rectangle(canvas, cv::Rect(x, 34, 16, 16), class_colour(c), cv::FILLED);
    cv::rectangle(canvas, cv::Rect(x, 34, 16, 16), cv::Scalar(120, 120, 120));
    put(canvas, kClassNames[c], cv::Point(x + 22, 47), 0.42, ink);
    x += 22 + text_size(kClassNames[c], 0.42).width + 18;
  }
  // Every other value on an axis whose labels would touch.
  const int r_every = text_size("0.000", 0.38).width + 6 > cell ? 2 : 1;
  for (int a = 0; a < na; ++a)
    for (int k = 0; k < nr; ++k) {
      const PrintingGamutTarget& t = gamut.targets[std::size_t(a * nr + k)];
      std::size_t c = 3;
      for (std::size_t m = 0; m < kPrintModes.size() && c == 3; ++m)
        if (t.error[m] < options.bound) c = m;
      const cv::Rect box(left + k * cell, plot_top + (na - 1 - a) * cell, cell, cell);
      cv::rectangle(canvas, box, class_colour(c), cv::FILLED);
      cv::rectangle(canvas, box, cv::Scalar(255, 255, 255));
      const double percent = 100 * t.error[2];
      const std::string e = percent < 99.995  ? printf_text("%.2f", percent)
                            : percent < 999.5 ? printf_text("%.0f", percent)
                                              : std::string(">999");
      const cv::Size s = text_size(e, 0.36);
      if (s.width + 4 <= cell)
        put(canvas, e, cv::Point(box.x + (cell - s.width) / 2, box.y + (cell + s.height) / 2), 0.36,
            c == 1 ? cv::Scalar(255, 255, 255) : ink);
    }
  for (int k = 0; k < nr; k += r_every) {
    const std::string v = printf_text("%.3f", options.roughness[std::size_t(k)]);
    put(canvas, v, cv::Point(left + k * cell + (cell - text_size(v, 0.38).width) / 2, plot_top + na * cell + 16), 0.38,
        ink);
  }
  for (int a = 0; a < na; ++a) {
    const std::string v = printf_text("%.3f", options.albedo[std::size_t(a)]);
    put(canvas, v, cv::Point(left - 8 - text_size(v, 0.38).width, plot_top + (na - 1 - a) * cell + cell / 2 + 4), 0.38,
        ink);
  }
  const std::string x_title = "specular roughness (Cook-Torrance alpha)";
  put(canvas, x_title,
      cv::Point(left + std::max(0, (nr * cell - text_size(x_title, 0.45).width) / 2), plot_top + na * cell + 40), 0.45,
      ink);
  cv::Mat label(ys.height + 8, ys.width + 4, CV_8UC3, cv::Scalar(250, 250, 250)), upright;
  put(label, y_title, cv::Point(2, ys.height + 2), 0.45, ink);
  cv::rotate(label, upright, cv::ROTATE_90_COUNTERCLOCKWISE);
  upright.copyTo(canvas(cv::Rect(4, plot_top + (na * cell - upright.rows) / 2, upright.cols, upright.rows)));
  return srgb8_to_linear(pixels);
}

}  // namespace biscale::mapping
