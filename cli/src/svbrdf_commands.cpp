// biscale svbrdf info | validate | import-pbr | slices
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/designed_svbrdf.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/pbr_import.hpp"
#include "biscale/core/svbrdf.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace biscale::cli {
namespace {

void print_warnings(const SvbrdfReport& report) {
  for (const auto& w : report.warnings) warn(w);
}

std::string describe(const Svbrdf& s) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%d x %d pixels, pitch %g mm (%g x %g mm)", s.width, s.height, s.pixel_pitch_mm,
                s.width * s.pixel_pitch_mm, s.height * s.pixel_pitch_mm);
  return buf;
}

void add_info(CLI::App& svbrdf, const GlobalOptions&) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = svbrdf.add_subcommand("info", "describe an SVBRDF folder");
  cmd->add_option("dir", *dir, "SVBRDF folder")->required();
  cmd->callback([dir] {
    SvbrdfReport report;
    const Svbrdf s = read_svbrdf(*dir, &report);
    std::printf("svbrdf: %s\n", dir->c_str());
    std::printf("size: %s\n", describe(s).c_str());
    if (const auto* maps = std::get_if<SvbrdfParameterMaps>(&s.reflectance)) {
      const ModelInfo& info = *maps->model;
      std::printf("reflectance: parameter maps of model '%s'\n", std::string(info.name).c_str());
      const int count = info.value_count();
      int offset = 0;
      for (const ParamInfo& p : info.params) {
        for (int c = 0; c < p.channels; ++c) {
          float lo = INFINITY, hi = -INFINITY;
          double sum = 0.0;
          for (std::size_t k = 0; k < s.pixel_count(); ++k) {
            const float v = maps->values[k * count + offset + c];
            lo = std::min(lo, v), hi = std::max(hi, v), sum += v;
          }
          std::string name(p.name);
          if (p.channels == 3) name += std::string(".") + "RGB"[c];
          std::printf("  %-10s min %-10.4g mean %-10.4g max %-10.4g (%s)\n", name.c_str(), lo,
                      sum / double(s.pixel_count()), hi, std::string(p.meaning).c_str());
        }
        offset += p.channels;
      }
    } else {
      const auto& pal = std::get<SvbrdfPalette>(s.reflectance);
      std::printf("reflectance: palette of %zu BRDFs\n", pal.brdfs.size());
      std::vector<std::size_t> counts(pal.brdfs.size(), 0);
      for (auto i : pal.index) ++counts[i];
      for (std::size_t e = 0; e < pal.brdfs.size(); ++e)
        std::printf("  [%zu] %-14s %8zu pixels  %s\n", e, pal.brdfs[e].kind().c_str(), counts[e],
                    pal.specs[e].dump().c_str());
    }
    double max_tilt = 0.0, mean_tilt = 0.0;
    for (const auto& n : s.normals) {
      const double t = std::acos(std::clamp(double(n.z()), -1.0, 1.0));
      max_tilt = std::max(max_tilt, t), mean_tilt += t;
    }
    std::printf("normals: mean tilt %.2f deg, max tilt %.2f deg\n", mean_tilt / double(s.pixel_count()) * 180.0 / kPi,
                max_tilt * 180.0 / kPi);
    if (!s.provenance.empty()) std::printf("provenance: %s\n", s.provenance.dump().c_str());
    print_warnings(report);
  });
}

void add_validate(CLI::App& svbrdf, const GlobalOptions& g) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = svbrdf.add_subcommand("validate", "check an SVBRDF folder; exit 1 with the first problem");
  cmd->add_option("dir", *dir, "SVBRDF folder")->required();
  cmd->callback([dir, &g] {
    SvbrdfReport report;
    const Svbrdf s = read_svbrdf(*dir, &report);
    print_warnings(report);
    info(g, "ok: " + *dir + ": " + describe(s) + (report.warnings.empty() ? "" : " (with warnings)"));
  });
}

void add_import_pbr(CLI::App& svbrdf, const GlobalOptions& g) {
  struct Args {
    std::string dir, color, roughness, normal, metalness, anisotropy, tangent, convention = "opengl", size, out;
    double pitch = 0.7;
    bool overwrite = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = svbrdf.add_subcommand("import-pbr", "import a metallic-roughness PBR texture set");
  auto* set =
      cmd->add_option("--set", a->dir, "folder of an ambientCG-style set (*_Color, *_Roughness, *_NormalGL, ...)");
  auto* color = cmd->add_option("--color", a->color, "base colour map (sRGB)");
  cmd->add_option("--roughness", a->roughness, "roughness map (linear)");
  cmd->add_option("--normal", a->normal, "tangent-space normal map");
  cmd->add_option("--metalness", a->metalness, "metalness map (optional)");
  cmd->add_option("--anisotropy", a->anisotropy, "anisotropy map, (a + 1) / 2 (optional)");
  cmd->add_option("--tangent", a->tangent, "tangent map, RGB-encoded like the normal map (optional)");
  cmd->add_option("--normal-convention", a->convention, "opengl (+Y up) or directx (-Y); --set infers it")
      ->check(CLI::IsMember({"opengl", "directx"}));
  cmd->add_option("--size", a->size, "resample to WIDTHxHEIGHT pixels");
  cmd->add_option("--pitch-mm", a->pitch, "pixel pitch in mm (the paper's patch)")->check(CLI::PositiveNumber);
  cmd->add_option("--out", a->out, "output SVBRDF folder")->required();
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output folder");
  set->excludes(color);
  cmd->callback([a, &g] {
    PbrTextureSet textures;
    if (!a->dir.empty()) {
      textures = PbrTextureSet::find_in(a->dir);
    } else {
      if (a->color.empty() || a->roughness.empty() || a->normal.empty())
        throw UsageError("give --set DIR, or --color, --roughness and --normal");
      textures.base_color = a->color;
      textures.roughness = a->roughness;
      textures.normal = a->normal;
      textures.convention = a->convention == "directx" ? NormalConvention::DirectX : NormalConvention::OpenGL;
    }
    if (!a->metalness.empty()) textures.metalness = a->metalness;
    if (!a->anisotropy.empty()) textures.anisotropy = a->anisotropy;
    if (!a->tangent.empty()) textures.tangent = a->tangent;
    PbrImportOptions options;
    if (!a->size.empty()) std::tie(options.width, options.height) = parse_size(a->size, "--size", kMaxSvbrdfSide);
    options.pixel_pitch_mm = a->pitch;
    SvbrdfReport report;
    const Svbrdf s = import_pbr(textures, options, &report);
    print_warnings(report);
    write_svbrdf(a->out, s, a->overwrite);
    info(g, "wrote " + a->out + ": " + describe(s));
  });
}

void add_slices(CLI::App& svbrdf, const GlobalOptions& g) {
  struct Args {
    std::string dir, out, view = "0,0";
    std::vector<std::string> pixels;
    int grid = 4, size = 128;
    bool degrees = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = svbrdf.add_subcommand(
      "slices", "slice images of the rotated BRDF (Eq. 1) at chosen pixels, as one contact sheet");
  cmd->add_option("dir", a->dir, "SVBRDF folder")->required();
  cmd->add_option("--pixel", a->pixels, "X,Y of a pixel (repeatable); default: an evenly spaced grid")->take_all();
  cmd->add_option("--grid", a->grid, "N: an N x N grid of pixels when no --pixel is given")->check(CLI::Range(1, 32));
  cmd->add_option("--view", a->view, "view direction THETA,PHI in the global frame");
  cmd->add_flag("--degrees", a->degrees, "angles in degrees");
  cmd->add_option("--size", a->size, "pixels per slice")->check(CLI::Range(8, 1024));
  cmd->add_option("--out", a->out, "output directory (sheet.exr, sheet.png, sheet.json)")->required();
  cmd->callback([a, &g] {
    const Vec3 wo = parse_direction(a->view, a->degrees, "--view");
    SvbrdfReport report;
    const Svbrdf s = read_svbrdf(a->dir, &report);
    print_warnings(report);
    std::vector<std::pair<int, int>> pixels;
    for (const auto& p : a->pixels) {
      const auto v = parse_numbers(p, 2, "--pixel");
      const int x = int(v[0]), y = int(v[1]);
      if (x != v[0] || y != v[1] || x < 0 || y < 0 || x >= s.width || y >= s.height)
        throw UsageError("--pixel " + p + ": expected integer coordinates inside " + std::to_string(s.width) + " x " +
                         std::to_string(s.height));
      pixels.emplace_back(x, y);
    }
    if (pixels.empty())
      for (int j = 0; j < a->grid; ++j)
        for (int i = 0; i < a->grid; ++i)
          pixels.emplace_back(int((i + 0.5) * s.width / a->grid), int((j + 0.5) * s.height / a->grid));

    const int cols = int(std::ceil(std::sqrt(double(pixels.size()))));
    const int rows = int((pixels.size() + cols - 1) / cols);
    constexpr int kGap = 2;
    const int tile = a->size + kGap;
    ImageF sheet(cols * tile + kGap, rows * tile + kGap, 3);
    nlohmann::json tiles = nlohmann::json::array();
    for (std::size_t k = 0; k < pixels.size(); ++k) {
      const auto [x, y] = pixels[k];
      const RotatedBrdf b = s.rotated_brdf_at(x, y);
      const ImageF slice =
          render_slice([&](const Vec3& wi, const Vec3& o) { return b.eval_cosine(wi, o); }, wo, a->size);
      const int ox = kGap + int(k % cols) * tile, oy = kGap + int(k / cols) * tile;
      for (int v = 0; v < a->size; ++v)
        for (int u = 0; u < a->size; ++u)
          for (int c = 0; c < 3; ++c) sheet.at(ox + u, oy + v, c) = slice.at(u, v, c);
      tiles.push_back({{"pixel", {x, y}}, {"tile_origin", {ox, oy}}});
    }
    const fs::path out(a->out);
    write_exr(out / "sheet.exr", sheet, {"R", "G", "B"},
              {{"biscale.content", "rho(n, t, wi, wo) (n.wi) per pixel; see sheet.json"}});
    const double exposure = auto_exposure(sheet);
    write_png(out / "sheet.png", sheet, exposure);
    json_util::write_file(out / "sheet.json",
                          {{"svbrdf", a->dir},
                           {"view", {{"theta", std::acos(wo.z())}, {"phi", std::atan2(wo.y(), wo.x())}}},
                           {"slice_size", a->size},
                           {"png_exposure", exposure},
                           {"tiles", tiles}});
    info(g, "wrote " + std::to_string(pixels.size()) + " slices to " + (out / "sheet.png").string());
  });
}

void add_design(CLI::App& svbrdf, const GlobalOptions& g) {
  struct Args {
    std::string out, size = "64x64";
    BrushedMedallionOptions options;
    double swirl_deg = 45.0;
    bool overwrite = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = svbrdf.add_subcommand(
      "design",
      "write the designed SVBRDF with an anisotropic part: a brushed-metal medallion (anisotropic GGX, swirling "
      "tangents) on a glossy ground, under bumps (samples/svbrdf/medallion is its 64 x 64)");
  cmd->add_option("--out", a->out, "output SVBRDF folder")->required();
  cmd->add_option("--size", a->size, "WIDTHxHEIGHT pixels")->capture_default_str();
  cmd->add_option("--pitch-mm", a->options.pixel_pitch_mm, "pixel pitch in mm")
      ->check(CLI::Range(0.001, 100.0))
      ->capture_default_str();
  cmd->add_option("--alpha-along", a->options.alpha_along, "the metal's GGX roughness along the brushing")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  cmd->add_option("--alpha-across", a->options.alpha_across, "and across it")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  cmd->add_option("--swirl", a->swirl_deg, "degrees the tangents turn from circles at the medallion's rim")
      ->check(CLI::Range(-360.0, 360.0))
      ->capture_default_str();
  cmd->add_option("--bump", a->options.bump_deg, "the bumps' steepest tilt, degrees")
      ->check(CLI::Range(0.0, 45.0))
      ->capture_default_str();
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output folder");
  cmd->callback([a, &g] {
    std::tie(a->options.width, a->options.height) = parse_size(a->size, "--size", kMaxSvbrdfSide);
    a->options.swirl_rad = a->swirl_deg * kPi / 180.0;
    as_usage([&] { a->options.validate(); });
    write_svbrdf(a->out, brushed_medallion(a->options), a->overwrite);
    info(g, "wrote " + a->out + ": " + describe(read_svbrdf(a->out)));
  });
}

}  // namespace

void add_svbrdf_commands(CLI::App& app, const GlobalOptions& g) {
  CLI::App* svbrdf = app.add_subcommand("svbrdf", "inspect, validate, import and picture SVBRDFs");
  svbrdf->require_subcommand(1);
  add_info(*svbrdf, g);
  add_validate(*svbrdf, g);
  add_import_pbr(*svbrdf, g);
  add_slices(*svbrdf, g);
  add_design(*svbrdf, g);
}

}  // namespace biscale::cli
