// biscale render: the predicted appearance of a mapped surface beside the
// input it reproduces, under point lights and environment maps.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/provenance.hpp"
#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/render.hpp"
#include "biscale/mapping/whole_surface.hpp"
#include "render_light.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace biscale::cli {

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
    as_usage([&] { a->options.validate(); });
    const auto [grid_theta, grid_phi] = parse_size(a->env_grid, "--env-grid", 1024);
    const ThetaPhiGrid env_grid{grid_theta, grid_phi};
    std::vector<LightSpec> lights;
    for (const std::string& text : a->lights) lights.push_back(parse_light(text, a->degrees, env_grid));
    if (lights.empty()) lights.push_back(default_light());
    const fs::path out(a->out);
    if (fs::exists(out) && !a->overwrite) throw Error(a->out + ": already exists; pass --overwrite to replace it");

    // The surface and the input it was mapped from.
    std::optional<mapping::Surface> surface;
    std::optional<gamut::Gamut> gamut;
    fs::path surface_dir;
    std::string svbrdf_path = a->svbrdf;
    if (!a->surface.empty()) {
      surface_dir = surface_folder(a->surface);
      if (svbrdf_path.empty() && fs::exists(fs::path(a->surface) / "run.json"))
        svbrdf_path = run_input(mapping::read_run_manifest(a->surface), a->surface, "svbrdf", "--svbrdf");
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

    json doc = {{"format", "biscale-render"},
                {"version", 1},
                {"pixels", {width, height}},
                {"view", {a->options.view.x(), a->options.view.y(), a->options.view.z()}},
                {"png_scale", render_png_scale(width, height)},
                {"neighbours", a->options.neighbours},
                {"subdivisions", a->options.subdivisions},
                {"env_grid", {grid_theta, grid_phi}},
                {"lights", json::array()}};
    write_directory_atomically(out, a->overwrite, [&](const fs::path& tmp) {
      const RenderJob job{input ? &*input : nullptr,
                          surface ? &*surface : nullptr,
                          gamut ? &*gamut : nullptr,
                          a->options,
                          a->exposure,
                          a->side_by_side};
      for (std::size_t k = 0; k < lights.size(); ++k) {
        const json entry = render_light(tmp, "light" + std::to_string(k + 1), lights[k], job, g);
        if (entry.contains("difference"))
          std::printf("%s %s: predicted against input, relative RMS difference %.2f%% (worst pixel %.2f%%)\n",
                      entry["name"].get<std::string>().c_str(), lights[k].text.c_str(),
                      100.0 * entry["difference"]["relative_rms"].get<double>(),
                      100.0 * entry["difference"]["worst_pixel_relative"].get<double>());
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
