#include "render_light.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace biscale::cli {
namespace {

ImageF enlarged(const ImageF& image, int scale) {
  ImageF out(image.width * scale, image.height * scale, image.channels);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < image.channels; ++c) out.at(x, y, c) = image.at(x / scale, y / scale, c);
  return out;
}

ImageF magnitude(ImageF image) {
  for (float& v : image.data) v = std::abs(v);
  return image;
}

// Images side by side, one pixel apart, the gap white at `exposure`.
ImageF side_by_side(const std::vector<const ImageF*>& images, double exposure) {
  int width = int(images.size()) - 1;
  for (const ImageF* i : images) width += i->width;
  ImageF out(width, images.front()->height, 3, float(1.0 / exposure));
  int x0 = 0;
  for (const ImageF* i : images) {
    for (int y = 0; y < i->height; ++y)
      for (int x = 0; x < i->width; ++x)
        for (int c = 0; c < 3; ++c) out.at(x0 + x, y, c) = i->at(x, y, c);
    x0 += i->width + 1;
  }
  return out;
}

}  // namespace

LightSpec parse_light(const std::string& text, bool degrees, const ThetaPhiGrid& env_grid) {
  const std::string option = "--light " + text;
  if (text.rfind("point:", 0) == 0)
    return {text, mapping::Lighting::point(parse_direction(text.substr(6), degrees, option))};
  if (text.rfind("env:", 0) == 0) {
    const fs::path file = text.substr(4);
    if (file.extension() != ".exr")
      throw UsageError(option + ": an environment map must be a latitude-longitude OpenEXR file (.exr)");
    if (!fs::is_regular_file(file)) throw UsageError(option + ": " + file.string() + " does not exist");
    const ImageF map = read_exr_float(file, {"R", "G", "B"});
    try {
      return {text, mapping::Lighting::environment(map, env_grid)};
    } catch (const Error& e) {
      throw Error(file.string() + ": " + e.what());
    }
  }
  throw UsageError(option + ": expected point:THETA,PHI or env:FILE.exr");
}

LightSpec default_light() { return {"point:30,0 (degrees)", mapping::Lighting::point(from_spherical(kPi / 6, 0.0))}; }

int render_png_scale(int width, int height) { return std::max(1, 512 / std::max(width, height)); }

json render_light(const fs::path& dir, const std::string& name, const LightSpec& light, const RenderJob& job,
                  const GlobalOptions& g) {
  json entry = {{"name", name}, {"light", light.text}, {"directions", light.lighting.directions.size()}};
  std::optional<ImageF> input, predicted;
  if (job.input) input = mapping::render_svbrdf(*job.input, light.lighting, job.options);
  if (job.surface) {
    ProgressBar bar(g, name + ": rendering the surface");
    predicted = mapping::render_surface(*job.surface, *job.gamut, light.lighting, job.options,
                                        [&](std::size_t d, std::size_t t) { bar.update(d, t); });
    bar.finish();
  }
  const ImageF& reference = input ? *input : *predicted;
  const double exposure = job.exposure > 0.0 ? job.exposure : auto_exposure(reference);
  const int scale = render_png_scale(reference.width, reference.height);
  entry["exposure"] = exposure;
  const auto write = [&](const std::string& what, const ImageF& image) {
    write_exr(dir / (name + "-" + what + ".exr"), image, {"R", "G", "B"});
    write_png(dir / (name + "-" + what + ".png"), enlarged(magnitude(image), scale), exposure);
  };
  if (input) write("input", *input);
  if (predicted) write("predicted", *predicted);
  if (input && predicted) {
    const mapping::RenderDifference d = mapping::compare_renders(*input, *predicted);
    write("difference", d.difference);
    entry["difference"] = {{"relative_rms", d.relative_rms}, {"worst_pixel_relative", d.worst_pixel}};
    if (job.side_by_side) {
      const ImageF shown = magnitude(d.difference);
      write_png(dir / (name + "-side_by_side.png"),
                enlarged(side_by_side({&*input, &*predicted, &shown}, exposure), scale), exposure);
    }
  }
  return entry;
}

}  // namespace biscale::cli
