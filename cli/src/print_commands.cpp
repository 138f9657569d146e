// biscale print: the printers' files of a mapped surface (paper Sec. 5)
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "biscale/charts/ink_image.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/provenance.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/print_files.hpp"
#include "biscale/mapping/whole_surface.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace biscale::cli {
namespace {

// What the print will look like from above, small: each pixel the mean
// predicted diffuse albedo of the inks of a block of `step` x `step` ink
// pixels.
ImageF ink_preview(const charts::InkImage& image, const gamut::Gamut& gamut, int step) {
  const auto& c = image.coverage;
  const std::size_t nc = image.channels.size();
  mapping::InkColours colours(gamut);
  ImageF out((c.width + step - 1) / step, (c.height + step - 1) / step, 3);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      Rgb sum = Rgb::Zero();
      int count = 0;
      for (int r = y * step; r < std::min(c.height, (y + 1) * step); ++r)
        for (int q = x * step; q < std::min(c.width, (x + 1) * step); ++q, ++count)
          sum += colours.albedo(std::span(&c.at(q, r, 0), nc));
      for (int k = 0; k < 3; ++k) out.at(x, y, k) = float(sum[k] / std::max(count, 1));
    }
  return out;
}

}  // namespace

void add_print_commands(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::string surface, gamut, out;
    mapping::PrintOptions options;
    bool overwrite = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "print",
      "the printers' files of a mapped surface: the block's STL (3D printer), the ink TIFF (UV printer), a "
      "full-colour 3MF");
  cmd->add_option("--surface", a->surface, "a 'biscale map' run folder (its stage3/) or a surface folder")->required();
  cmd->add_option("--gamut", a->gamut, "the gamut the surface was mapped with (for the preview's colours)")->required();
  cmd->add_option("--out", a->out, "output directory (print.stl, print.3mf, inks.tif, preview.png, print.json)")
      ->required();
  cmd->add_option("--base-mm", a->options.base_mm, "solid block under the lowest vertex, mm")
      ->check(CLI::Range(0.5, 100.0))
      ->capture_default_str();
  cmd->add_option("--dpi", a->options.vernier.dpi, "the UV printer's resolution")
      ->check(CLI::Range(72.0, 9600.0))
      ->capture_default_str();
  cmd->add_option("--light-ink", a->options.light_ink, "the ink left off the colour scale's bars")
      ->capture_default_str();
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output directory");
  cmd->callback([a, &g] {
    as_usage([&] { a->options.validate(); });
    const fs::path dir = surface_folder(a->surface);
    const fs::path out(a->out);
    if (fs::exists(out) && !a->overwrite) throw Error(a->out + ": already exists; pass --overwrite to replace it");
    const mapping::Surface surface = mapping::read_surface(dir);
    const json surface_doc = json_util::parse_file(dir / "surface.json");
    const gamut::Gamut gamut = gamut::read_gamut(a->gamut);
    const std::vector<std::string>& channels = gamut.data().channels;
    if (surface_doc.value("channels", json::array()) != json(channels))
      throw Error(a->gamut + ": its ink channels " + json(channels).dump() + " are not the surface's " +
                  surface_doc.value("channels", json::array()).dump() + "; give the gamut it was mapped with");
    if (std::find(channels.begin(), channels.end(), a->options.light_ink) == channels.end())
      throw UsageError("--light-ink: " + a->options.light_ink + " is not one of the gamut's inks " +
                       json(channels).dump());
    const mapping::PrintLayout layout = mapping::print_layout(surface, a->options);
    json doc;
    write_directory_atomically(out, a->overwrite, [&](const fs::path& tmp) {
      info(g, "writing the block's mesh");
      const mapping::StlSummary stl = mapping::write_print_stl(tmp / "print.stl", surface, a->options);
      info(g, "writing the full-colour model (3MF)");
      mapping::write_print_3mf(tmp / "print.3mf", surface, gamut, a->options);
      info(g, "writing the ink image (" + std::to_string(layout.image_width) + " x " +
                  std::to_string(layout.image_height) + " pixels)");
      const charts::InkImage inks = mapping::print_ink_image(surface, channels, a->options);
      charts::write_ink_tiff(tmp / "inks.tif", inks);
      const int step = std::max(1, (std::max(layout.image_width, layout.image_height) + 1023) / 1024);
      write_png(tmp / "preview.png", ink_preview(inks, gamut, step));
      json files = json::object();
      for (const char* name : {"print.stl", "print.3mf", "inks.tif", "preview.png"})
        files[name] = {{"sha256", sha256_of_file(tmp / name)}, {"bytes", fs::file_size(tmp / name)}};
      doc = {{"format", "biscale-print"},
             {"version", 1},
             {"block_mm",
              {{"x", {layout.x_min, layout.x_max}},
               {"y", {layout.y_min, layout.y_max}},
               {"z", {0.0, stl.max[2]}},
               {"base", a->options.base_mm}}},
             {"surface_mm", {{"x", {0.0, layout.surface_w_mm}}, {"y", {0.0, layout.surface_h_mm}}}},
             {"surface_pixels", {surface.width, surface.height}},
             {"pitch_mm", surface.geometry.pitch_mm},
             {"stl", {{"triangles", stl.triangles}, {"volume_mm3", stl.volume_mm3}, {"units", "mm"}}},
             {"ink_image",
              {{"dpi", a->options.vernier.dpi},
               {"pixels", {layout.image_width, layout.image_height}},
               {"channels", channels},
               {"origin", "top-left pixel's corner at the block's (x min, y max)"},
               {"light_ink", a->options.light_ink}}},
             {"vernier", charts::vernier_geometry(a->options.vernier)},
             {"files", files},
             {"provenance",
              {{"surface", fs::absolute(dir).string()},
               {"surface_sha256", sha256_of_file(dir / "patches.bin")},
               {"gamut", a->gamut},
               {"date", utc_timestamp()},
               {"software", "biscale " BISCALE_VERSION}}}};
      json_util::write_file(tmp / "print.json", doc);
    });
    std::printf("print: block %.2f x %.2f x %.2f mm, %llu triangles, volume %.1f mm^3; ink image %d x %d at %.0f dpi\n",
                layout.x_max - layout.x_min, layout.y_max - layout.y_min, doc["block_mm"]["z"][1].get<double>(),
                static_cast<unsigned long long>(doc["stl"]["triangles"].get<std::uint64_t>()),
                doc["stl"]["volume_mm3"].get<double>(), layout.image_width, layout.image_height,
                a->options.vernier.dpi);
    info(g, "wrote " + a->out + " (print.stl, print.3mf, inks.tif, preview.png, print.json)");
  });
}

}  // namespace biscale::cli
