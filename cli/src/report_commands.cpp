// biscale report: one HTML page that shows a run of 'biscale map' to a
// person: the print's predicted appearance beside its input, every stage's
// errors, the gamut, the print files, and where it all came from.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/provenance.hpp"
#include "biscale/gamut/gamut_plot.hpp"
#include "render_light.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace biscale::cli {
namespace {

// The stages of 'biscale map' (mapping::kRunStageNames) as the page shows them.
constexpr std::array<const char*, 3> kStageLabels{"1. BRDF mapping", "2. Shading frames", "3. Whole surface"};

std::string escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string format(const char* pattern, double value) {
  char text[64];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

std::string percent(const json& value) {
  return value.is_number() ? format("%.2f%%", 100.0 * value.get<double>()) : "-";
}

std::string figure(const std::string& src, const std::string& caption, const std::string& css_class = "") {
  return "<figure" + (css_class.empty() ? std::string() : " class=\"" + css_class + "\"") + "><img src=\"" +
         escape(src) + "\" alt=\"" + escape(caption) + "\"><figcaption>" + escape(caption) + "</figcaption></figure>\n";
}

// A histogram of per-pixel errors (percent) as inline SVG: 20 bins from 0 to
// a round maximum, the counts above the bars.
std::string svg_histogram(const std::vector<float>& errors, const std::string& title) {
  const float top = *std::max_element(errors.begin(), errors.end()) * 100.0f;
  double range = 1.0;
  for (const double step : {1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0})
    if ((range = step) >= top) break;
  constexpr int kBins = 20, kW = 420, kH = 160, kLeft = 36, kBottom = 28;
  std::vector<int> count(kBins, 0);
  for (const float e : errors) ++count[std::size_t(std::clamp(int(100.0 * e / range * kBins), 0, kBins - 1))];
  const int most = *std::max_element(count.begin(), count.end());
  std::ostringstream s;
  s << "<figure><svg class=\"hist\" width=\"" << kW << "\" height=\"" << kH << "\" viewBox=\"0 0 " << kW << ' ' << kH
    << "\" role=\"img\" aria-label=\"" << escape(title) << "\">";
  const double bar = double(kW - kLeft - 8) / kBins, plot_h = kH - kBottom - 14;
  for (int b = 0; b < kBins; ++b) {
    if (count[std::size_t(b)] == 0) continue;
    const double h = plot_h * count[std::size_t(b)] / most, x = kLeft + b * bar, y = kH - kBottom - h;
    s << "<rect x=\"" << x << "\" y=\"" << y << "\" width=\"" << bar - 1 << "\" height=\"" << h
      << "\" fill=\"#3b6ea5\"><title>" << count[std::size_t(b)] << " pixels</title></rect>";
  }
  s << "<line x1=\"" << kLeft << "\" y1=\"" << kH - kBottom << "\" x2=\"" << kW - 8 << "\" y2=\"" << kH - kBottom
    << "\" stroke=\"#333\"/>";
  for (int t = 0; t <= 4; ++t)
    s << "<text x=\"" << kLeft + t * (kW - kLeft - 8) / 4.0 << "\" y=\"" << kH - kBottom + 16
      << "\" font-size=\"11\" text-anchor=\"middle\">" << format("%g%%", range * t / 4) << "</text>";
  s << "<text x=\"4\" y=\"12\" font-size=\"11\">" << most << " px</text></svg><figcaption>" << escape(title)
    << "</figcaption></figure>\n";
  return s.str();
}

// A table of a JSON object's scalar members, nested ones flattened with dots.
void key_values(std::ostringstream& html, const json& object, const std::string& prefix = "") {
  for (const auto& [key, value] : object.items()) {
    if (value.is_object()) {
      key_values(html, value, prefix + key + ".");
      continue;
    }
    html << "<tr><th>" << escape(prefix + key) << "</th><td>"
         << escape(value.is_string() ? value.get<std::string>() : value.dump()) << "</td></tr>\n";
  }
}

constexpr const char* kStyle = R"(body{font-family:"DejaVu Sans",sans-serif;margin:2em auto;max-width:1200px;color:#222}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left;
font-size:.9em}th{background:#f3f3f3}figure{display:inline-block;margin:.4em 1em .8em 0;vertical-align:top}
figure img{max-width:100%;image-rendering:pixelated;border:1px solid #ddd}figcaption{font-size:.85em;color:#555}
code{font-size:.9em}.missing{outline:3px solid #c00}.note{color:#555;font-size:.9em}.map img{width:340px})";

// Marks images that did not decode (e.g. a file moved away from the page),
// and records how many did, on the body.
constexpr const char* kImageCheck = R"(window.addEventListener("load",function(){
var all=document.images,ok=0;for(var i=0;i<all.length;++i){var im=all[i];
if(im.complete&&im.naturalWidth>0){++ok}else{im.classList.add("missing");im.title="this image did not load"}}
document.body.setAttribute("data-images",ok+"/"+all.length)});)";

}  // namespace

void add_report_commands(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::string run, out, gamut, svbrdf, print, env_grid = "8x32";
    std::vector<std::string> lights;
    bool degrees = false, overwrite = false;
    int subdivisions = 16;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "one HTML page about a 'biscale map' run: the print's predicted appearance beside its input under several "
      "lights, every stage's errors, the gamut, the print files and their checksums, provenance");
  cmd->add_option("run", a->run, "the run folder ('biscale map --out RUN')")->required();
  cmd->add_option("--out", a->out, "output directory (report.html, images/, render/)")->required();
  cmd->add_option("--gamut", a->gamut, "the gamut (default: the run's, from run.json)");
  cmd->add_option("--svbrdf", a->svbrdf, "the input SVBRDF (default: the run's, from run.json)");
  cmd->add_option("--print", a->print, "a 'biscale print' folder of this run's surface, to list its files");
  cmd->add_option("--light", a->lights,
                  "as 'biscale render --light', repeatable (default: point lights at 30,0 and 60,210 degrees)");
  cmd->add_flag("--degrees", a->degrees, "angles of --light in degrees");
  cmd->add_option("--env-grid", a->env_grid, "THETAxPHI cells an environment map is integrated over")
      ->capture_default_str();
  cmd->add_option("--subdivisions", a->subdivisions, "visibility sample points per facet edge in the renders")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output directory");
  cmd->callback([a, &g] {
    const fs::path run_dir(a->run);
    const mapping::RunManifest run = mapping::read_run_manifest(run_dir);
    const fs::path out(a->out);
    if (fs::exists(out) && !a->overwrite) throw Error(a->out + ": already exists; pass --overwrite to replace it");
    const auto [grid_theta, grid_phi] = parse_size(a->env_grid, "--env-grid", 1024);
    std::vector<LightSpec> lights;
    for (const std::string& text : a->lights) lights.push_back(parse_light(text, a->degrees, {grid_theta, grid_phi}));
    if (lights.empty()) {
      lights.push_back(parse_light("point:30,0", true, {grid_theta, grid_phi}));
      lights.push_back(parse_light("point:60,210", true, {grid_theta, grid_phi}));
    }
    const std::string gamut_path = a->gamut.empty() ? run_input(run, run_dir, "gamut", "--gamut") : a->gamut;
    const std::string svbrdf_path = a->svbrdf.empty() ? run_input(run, run_dir, "svbrdf", "--svbrdf") : a->svbrdf;
    const gamut::Gamut gamut = gamut::read_gamut(gamut_path);
    const Svbrdf input = read_svbrdf(svbrdf_path);
    const bool has_surface = run.stages.contains("surface") && fs::exists(run_dir / "stage3" / "surface.json");
    std::optional<mapping::Surface> surface;
    if (has_surface) surface = mapping::read_surface(run_dir / "stage3");
    if (surface && (surface->width != input.width || surface->height != input.height))
      throw Error(svbrdf_path + ": the SVBRDF is " + std::to_string(input.width) + " x " +
                  std::to_string(input.height) + " pixels, the run's surface " + std::to_string(surface->width) +
                  " x " + std::to_string(surface->height) + "; give the input it was mapped from with --svbrdf");
    std::optional<json> print;
    if (!a->print.empty()) {
      const fs::path print_file = fs::path(a->print) / "print.json";
      if (!fs::exists(print_file)) throw Error(a->print + ": not a print folder (no print.json)");
      print = json_util::parse_file(print_file);
      json_util::require_format(*print, "biscale-print", 1, print_file.string());
    }

    std::ostringstream html;
    write_directory_atomically(out, a->overwrite, [&](const fs::path& tmp) {
      fs::create_directories(tmp / "images");
      fs::create_directories(tmp / "render");
      const std::string title = "biscale report: " + fs::absolute(run_dir).lexically_normal().filename().string();
      html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << escape(title)
           << "</title>\n<style>" << kStyle << "</style></head>\n<body>\n<h1>" << escape(title) << "</h1>\n";
      html << "<p>Input <code>" << escape(svbrdf_path) << "</code>: " << input.width << " x " << input.height
           << " pixels at " << format("%.3g", input.pixel_pitch_mm) << " mm ("
           << format("%.1f", input.width * input.pixel_pitch_mm) << " x "
           << format("%.1f", input.height * input.pixel_pitch_mm) << " mm). Gamut <code>" << escape(gamut_path)
           << "</code>: " << gamut.data().basis.size() << " basis terms, inks "
           << escape(json(gamut.data().channels).dump()) << ".</p>\n";

      // Appearance.
      html << "<h2>Predicted appearance</h2>\n";
      if (!surface) {
        html << "<p class=\"note\">This run has no whole surface yet (stage 3): only the input is rendered.</p>\n";
      } else {
        html << "<p class=\"note\">Input | predicted print | difference (magnitude, same exposure). Each input pixel "
                "is one square, seen orthographically from above; the print's pixels are its patches with their "
                "inks, visibility cast against their real neighbours.</p>\n";
      }
      mapping::RenderOptions options;
      options.neighbours = int(run.options.value("neighbours", 1));
      options.subdivisions = a->subdivisions;
      const RenderJob job{&input, surface ? &*surface : nullptr, &gamut, options, 0.0, bool(surface)};
      for (std::size_t k = 0; k < lights.size(); ++k) {
        const std::string name = "light" + std::to_string(k + 1);
        const json entry = render_light(tmp / "render", name, lights[k], job, g);
        const std::string caption =
            lights[k].text + (entry.contains("difference")
                                  ? ": relative RMS difference " + percent(entry["difference"]["relative_rms"]) +
                                        ", worst pixel " + percent(entry["difference"]["worst_pixel_relative"])
                                  : "");
        html << figure("render/" + name + (surface ? "-side_by_side.png" : "-input.png"), caption);
      }

      // Stages.
      html << "<h2>Mapping stages</h2>\n<table><tr><th>stage</th><th>pixels</th><th>clusters</th>"
              "<th>mapped mean</th><th>p95</th><th>max</th><th>printed mean</th><th>p95</th><th>max</th>"
              "<th>seconds</th><th>patches.bin</th></tr>\n";
      for (std::size_t s = 0; s < kStageLabels.size(); ++s) {
        const auto it = run.stages.find(mapping::kRunStageNames[s]);
        if (it == run.stages.end()) continue;
        const mapping::RunStage& st = it->second;
        const fs::path patches = run_dir / ("stage" + std::to_string(s + 1)) / "patches.bin";
        html << "<tr><td>" << kStageLabels[s] << "</td><td>" << st.pixels << "</td><td>"
             << (s < 2 ? std::to_string(st.clusters) : "-") << "</td>";
        for (const mapping::ErrorDistribution* e : {&st.error_mapped, &st.error_printed})
          for (const double q : {e->mean, e->p95, e->max}) html << "<td>" << percent(q) << "</td>";
        html << "<td>" << format("%.1f", st.seconds) << "</td><td>"
             << (fs::exists(patches) ? std::to_string(fs::file_size(patches)) + " B" : "-") << "</td></tr>\n";
      }
      html << "</table>\n";
      for (std::size_t s = 0; s < kStageLabels.size(); ++s) {
        const fs::path dir = run_dir / ("stage" + std::to_string(s + 1));
        if (!run.stages.contains(mapping::kRunStageNames[s]) || !fs::exists(dir / "errors.exr")) continue;
        html << "<h3>" << kStageLabels[s] << "</h3>\n";
        std::vector<std::string> maps{"mapped", "printed"};
        if (s == 2) maps.insert(maps.begin(), "before");
        for (const std::string& m : maps) {
          const std::string file = "stage" + std::to_string(s + 1) + "-error_" + m + ".png";
          fs::copy_file(dir / ("error_" + m + ".png"), tmp / "images" / file);
          html << figure("images/" + file,
                         "per-pixel error, " +
                             (m == "before" ? std::string("tiled, before the sweeps and the boundary refit") : m),
                         "map");
        }
        const ImageF printed = read_exr_float(dir / "errors.exr", {"printed"});
        html << svg_histogram(printed.data, "printed error, pixels per bin");
      }

      // Gamut.
      write_png(tmp / "images" / "gamut.png", gamut::plot_isotropic_gamut(gamut));
      write_png(tmp / "images" / "basis.png", gamut::plot_basis(gamut));
      html << "<h2>Gamut</h2>\n"
           << figure("images/gamut.png",
                     "printable gamut: specular roughness against specular albedo, coloured by diffuse albedo")
           << figure("images/basis.png", "the basis BRDFs' slices");
      if (!gamut.data().fit.size_curve.empty()) {
        write_png(tmp / "images" / "basis_sizes.png", gamut::plot_basis_sizes(gamut));
        html << figure("images/basis_sizes.png", "the basis fit's error against N_m: " + gamut.data().fit.size_choice);
      }

      // Print.
      html << "<h2>Print</h2>\n";
      if (!print) {
        html << "<p class=\"note\">No print folder given (<code>--print</code>).</p>\n";
      } else {
        const json& p = *print;
        html << "<p>Block " << escape(p.value("block_mm", json()).dump()) << " mm; "
             << escape(p.value("stl", json()).dump()) << "; ink image "
             << escape(p.value("ink_image", json::object()).value("pixels", json()).dump()) << " pixels at "
             << escape(p.value("ink_image", json::object()).value("dpi", json()).dump())
             << " dpi.</p>\n<table><tr><th>file</th><th>bytes</th>"
             << "<th>SHA-256</th></tr>\n";
        const json files = p.value("files", json::object());
        for (const auto& [name, f] : files.items())
          html << "<tr><td>" << escape(name) << "</td><td>" << f.value("bytes", json()).dump() << "</td><td><code>"
               << escape(f.value("sha256", std::string())) << "</code></td></tr>\n";
        html << "</table>\n";
        const fs::path preview = fs::path(a->print) / "preview.png";
        if (fs::exists(preview)) {
          fs::copy_file(preview, tmp / "images" / "print_preview.png");
          html << figure("images/print_preview.png", "the ink image from above (predicted diffuse albedo)");
        }
      }

      // Provenance.
      html << "<h2>Provenance</h2>\n<table>\n";
      key_values(html,
                 {{"svbrdf", {{"path", run.svbrdf.path}, {"fingerprint", run.svbrdf.fingerprint}}},
                  {"gamut", {{"path", run.gamut.path}, {"fingerprint", run.gamut.fingerprint}}}},
                 "inputs.");
      key_values(html, run.options, "options.");
      html << "<tr><th>run created</th><td>" << escape(run.created) << "</td></tr>\n"
           << "<tr><th>run software</th><td>" << escape(run.software) << "</td></tr>\n";
      if (print) key_values(html, print->value("provenance", json::object()), "print.");
      html << "<tr><th>report</th><td>" << escape(utc_timestamp()) << ", biscale " BISCALE_VERSION "</td></tr>\n"
           << "</table>\n<script>" << kImageCheck << "</script>\n</body></html>\n";
      write_text_atomically(tmp / "report.html", html.str());
    });
    info(g, "wrote " + a->out + "/report.html (open it in a browser; images in images/ and render/)");
  });
}

}  // namespace biscale::cli
