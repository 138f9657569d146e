// biscale render: the predicted appearance of a mapped surface beside the
// input it reproduces, under point lights and environment maps.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/provenance.hpp"
#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/render.hpp"
#include "biscale/mapping/whole_surface.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace biscale::cli {
namespace {

struct LightSpec {
  std::string text;  // as given
  mapping::Lighting lighting;
};

// "point:THETA,PHI" or "env:FILE.exr".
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

// Each pixel as a square of `scale` x `scale` pixels, so that small inputs
// can be seen.
ImageF enlarged(const ImageF& image, int scale) {
  ImageF out(image.width * scale, image.height * scale, image.channels);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < image.channels; ++c) out.at(x, y, c) = image.at(x / scale, y / scale, c);
  return out;
}

// Images side by side with a white gap of `gap` pixels (linear 1 / exposure,
// so that it shows white whatever the exposure).
ImageF side_by_side(const std::vector<const ImageF*>& images, int gap, double exposure) {
  int width = gap * int(images.size() - 1);
  for (const ImageF* i : images) width += i->width;
  ImageF out(width, images.front()->height, 3, float(1.0 / exposure));
  int x0 = 0;
  for (const ImageF* i : images) {
    for (int y = 0; y < i->height; ++y)
      for (int x = 0; x < i->width; ++x)
        for (int c = 0; c < 3; ++c) out.at(x0 + x, y, c) = i->at(x, y, c);
    x0 += i->width + gap;
  }
  return out;
}

}  // namespace

void add_render_commands(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::string surface, gamut, svbrdf, out, view = "0,0", env_grid = "8x32";
    std::vector<std::string> lights;
    mapping::RenderOptions options;
    double exposure = 0.0;
    bool degrees = false, side_by_side = false, overwrite = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "the predicted appearance of a mapped surface (its inks on its facets, with its real neighbours' visibility) "
      "and of the input SVBRDF, one value per input pixel, orthographic, under point lights and environment maps");
  cmd->add_option("--surface", a->surface, "a 'biscale map' run folder (its stage3/) or a surface folder");
  cmd->add_option("--gamut", a->gamut, "the gamut the surface was mapped with (its inks' BRDFs)");
  cmd->add_option("--svbrdf", a->svbrdf,
                  "the input SVBRDF to render beside it (default: the run's input, from run.json); alone, renders "
                  "the input only");
  cmd->add_option("--out", a->out, "output directory (lightK-*.exr/.png, render.json)")->required();
  cmd->add_option("--light", a->lights,
                  "point:THETA,PHI (a distant point light, irradiance 1) or env:FILE.exr (a latitude-longitude "
                  "environment map, +Z up); repeatable (default: point:0.5236,0, 30 degrees towards +X)");
  cmd->add_flag("--degrees", a->degrees, "angles of --light and --view in degrees");
  cmd->add_option("--view", a->view, "the camera's direction THETA,PHI (0,0: looking straight down)")
      ->capture_default_str();
  cmd->add_option("--env-grid", a->env_grid, "THETAxPHI cells an environment map is integrated over")
      ->capture_default_str();
  cmd->add_option("--neighbours", a->options.neighbours, "pixels on each side whose relief shadows a pixel")
      ->check(CLI::Range(0, 8))
      ->capture_default_str();
  cmd->add_option("--subdivisions", a->options.subdivisions, "visibility sample points per facet edge")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--exposure", a->exposure,
                  "PNG scale factor (default: each light's 99th percentile of the input, or of the surface, is "
                  "white)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--side-by-side", a->side_by_side,
                "also write lightK-side_by_side.png: input | predicted | difference");
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output directory");
  cmd->callback([a, &g] {
    if (a->surface.empty() && a->svbrdf.empty()) throw UsageError("give --surface, --svbrdf or both");
    if (!a->surface.empty() && a->gamut.empty()) throw UsageError("--surface needs --gamut (its inks' BRDFs)");
    a->options.view = parse_direction(a->view, a->degrees, "--view");
    a->options.validate();
    const auto [grid_theta, grid_phi] = parse_size(a->env_grid, "--env-grid", 1024);
    const ThetaPhiGrid env_grid{grid_theta, grid_phi};
    std::vector<LightSpec> lights;
    for (const std::string& text : a->lights) lights.push_back(parse_light(text, a->degrees, env_grid));
    if (lights.empty())
      lights.push_back({"point:30deg,0 (default)", mapping::Lighting::point(from_spherical(kPi / 6, 0.0))});
    const fs::path out(a->out);
    if (fs::exists(out) && !a->overwrite) throw Error(a->out + ": already exists; pass --overwrite to replace it");

    // The surface and the input it was mapped from.
    std::optional<mapping::Surface> surface;
    std::optional<gamut::Gamut> gamut;
    fs::path surface_dir;
    std::string svbrdf_path = a->svbrdf;
    if (!a->surface.empty()) {
      surface_dir = a->surface;
      const fs::path run_file = surface_dir / "run.json";
      if (!fs::exists(surface_dir / "surface.json") && fs::exists(surface_dir / "stage3" / "surface.json"))
        surface_dir /= "stage3";
      if (!fs::exists(surface_dir / "surface.json"))
        throw Error(a->surface + ": no surface.json here or in stage3/; run 'biscale map' through stage 3 first");
      if (svbrdf_path.empty() && fs::exists(run_file)) {
        const json run = json_util::parse_file(run_file);
        json_util::require_format(run, "biscale-run", 1, run_file.string());
        const json& inputs = json_util::require(run, "inputs", run_file.string());
        svbrdf_path = json_util::get_string(json_util::require(inputs, "svbrdf", run_file.string() + ": inputs"),
                                            "path", run_file.string() + ": inputs.svbrdf");
        if (!fs::exists(fs::path(svbrdf_path) / "svbrdf.json"))
          throw Error(run_file.string() + ": inputs.svbrdf.path: " + svbrdf_path +
                      " (the run's input) is not there any more; give it with --svbrdf");
      }
      surface = mapping::read_surface(surface_dir);
      gamut = gamut::read_gamut(a->gamut);
    }
    std::optional<Svbrdf> input;
    if (!svbrdf_path.empty()) {
      input = read_svbrdf(svbrdf_path);
      if (surface && (input->width != surface->width || input->height != surface->height))
        throw Error(svbrdf_path + ": the SVBRDF is " + std::to_string(input->width) + " x " +
                    std::to_string(input->height) + " pixels, the surface " + std::to_string(surface->width) + " x " +
                    std::to_string(surface->height) + "; give the input it was mapped from");
    }
    if (a->side_by_side && !(surface && input))
      throw UsageError("--side-by-side needs both a surface and its input SVBRDF");
    const int width = surface ? surface->width : input->width, height = surface ? surface->height : input->height;
    const int scale = std::max(1, 512 / std::max(width, height));

    json doc = {{"format", "biscale-render"},
                {"version", 1},
                {"pixels", {width, height}},
                {"view", {a->options.view.x(), a->options.view.y(), a->options.view.z()}},
                {"png_scale", scale},
                {"neighbours", a->options.neighbours},
                {"subdivisions", a->options.subdivisions},
                {"env_grid", {grid_theta, grid_phi}},
                {"lights", json::array()}};
    write_directory_atomically(out, a->overwrite, [&](const fs::path& tmp) {
      for (std::size_t k = 0; k < lights.size(); ++k) {
        const std::string name = "light" + std::to_string(k + 1);
        json entry = {{"name", name}, {"light", lights[k].text}, {"directions", lights[k].lighting.directions.size()}};
        std::optional<ImageF> predicted, reference;
        if (input) reference = mapping::render_svbrdf(*input, lights[k].lighting, a->options);
        if (surface) {
          ProgressBar bar(g, name + ": rendering the surface");
          predicted = mapping::render_surface(*surface, *gamut, lights[k].lighting, a->options,
                                              [&](std::size_t d, std::size_t t) { bar.update(d, t); });
          bar.finish();
        }
        const double exposure = a->exposure > 0.0 ? a->exposure : auto_exposure(reference ? *reference : *predicted);
        entry["exposure"] = exposure;
        const auto write = [&](const std::string& what, const ImageF& image) {
          write_exr(tmp / (name + "-" + what + ".exr"), image, {"R", "G", "B"});
          ImageF shown = image;
          for (float& v : shown.data) v = std::abs(v);
          write_png(tmp / (name + "-" + what + ".png"), enlarged(shown, scale), exposure);
        };
        if (reference) write("input", *reference);
        if (predicted) write("predicted", *predicted);
        if (reference && predicted) {
          ImageF difference = *predicted;
          double num = 0.0, den = 0.0, worst = 0.0;
          for (std::size_t i = 0; i < difference.data.size(); ++i) {
            difference.data[i] -= reference->data[i];
            num += double(difference.data[i]) * difference.data[i];
            den += double(reference->data[i]) * reference->data[i];
          }
          for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x) {
              double d2 = 0.0, r2 = 0.0;
              for (int c = 0; c < 3; ++c) {
                d2 += double(difference.at(x, y, c)) * difference.at(x, y, c);
                r2 += double(reference->at(x, y, c)) * reference->at(x, y, c);
              }
              if (r2 > 0.0) worst = std::max(worst, std::sqrt(d2 / r2));
            }
          write("difference", difference);
          const double relative = den > 0.0 ? std::sqrt(num / den) : 0.0;
          entry["difference"] = {{"relative_rms", relative}, {"worst_pixel_relative", worst}};
          std::printf("%s %s: predicted against input, relative RMS difference %.2f%% (worst pixel %.2f%%)\n",
                      name.c_str(), lights[k].text.c_str(), 100.0 * relative, 100.0 * worst);
          if (a->side_by_side) {
            ImageF shown = difference;
            for (float& v : shown.data) v = std::abs(v);
            write_png(tmp / (name + "-side_by_side.png"),
                      enlarged(side_by_side({&*reference, &*predicted, &shown}, 1, exposure), scale), exposure);
          }
        }
        doc["lights"].push_back(entry);
      }
      doc["provenance"] = {{"surface", surface_dir.empty() ? json() : json(fs::absolute(surface_dir).string())},
                           {"svbrdf", svbrdf_path.empty() ? json() : json(svbrdf_path)},
                           {"gamut", a->gamut.empty() ? json() : json(a->gamut)},
                           {"date", utc_timestamp()},
                           {"software", "biscale " BISCALE_VERSION}};
      json_util::write_file(tmp / "render.json", doc);
    });
    info(g, "wrote " + a->out + " (" + std::to_string(lights.size()) + " light(s), render.json)");
  });
}

}  // namespace biscale::cli
