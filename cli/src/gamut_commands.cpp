// biscale gamut build | info | query | plot
#include <cmath>
#include <filesystem>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/gamut/gamut_plot.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace biscale::cli {
namespace {

std::string format_weights(const Eigen::VectorXd& w) {
  std::string s;
  char buf[32];
  for (Eigen::Index m = 0; m < w.size(); ++m) {
    std::snprintf(buf, sizeof buf, "%s%.4f", m ? "," : "", w[m]);
    s += buf;
  }
  return s;
}

std::string format_ink(const gamut::InkValues& ink) {
  std::string s;
  for (std::size_t k = 0; k < ink.size(); ++k) s += (k ? "," : "") + std::to_string(int(ink[k]));
  return s;
}

void add_build(CLI::App& parent, const GlobalOptions& g) {
  struct Args {
    std::string measurements, out;
    gamut::GamutOptions options;
    std::string ink_space = gamut::to_string(gamut::GamutOptions().interpolation.space);
    std::string terms = "auto";
    std::string terms_range = "4..16";
    bool overwrite = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = parent.add_subcommand("build", "fit the ink basis and build the gamut from a chart's measurements");
  cmd->add_option("--measurements", a->measurements, "measurements.json (or its folder) from 'biscale reconstruct'")
      ->required();
  cmd->add_option("--out", a->out, "gamut file to write (e.g. inks.gamut)")->required();
  cmd->add_option("--terms", a->terms,
                  "basis BRDFs N_m: 1 to 16 (6 is the paper's), or auto: sizes from the smallest of --terms-range up, "
                  "each grown from the last, until one fits with a mean error of at most 2% (if none does, the "
                  "smallest within 0.5 points of the largest)")
      ->check(CLI::Validator(
          [](std::string& v) {
            return v == "auto" || CLI::Range(1, 16)(v).empty() ? std::string()
                                                               : "must be auto or a size 1 to 16, not '" + v + "'";
          },
          "auto|1..16"))
      ->capture_default_str();
  cmd->add_option("--terms-range", a->terms_range, "MIN..MAX: the sizes --terms auto may fit")->capture_default_str();
  cmd->add_option("--restarts", a->options.basis.restarts, "random ACLS starts")->check(CLI::Range(0, 100));
  cmd->add_option("--neighbours", a->options.interpolation.neighbours, "K of the ink interpolation")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--ink-space", a->ink_space,
                  "coordinates of the interpolation's weights: tone (each ink channel through its tone curve, "
                  "estimated from the measurements) or coverage (the ink values, as the paper)")
      ->check(CLI::IsMember({"tone", "coverage"}));
  cmd->add_option("--lut-levels", a->options.lut_levels, "lookup-table samples per ink channel")
      ->check(CLI::Range(2, 256));
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing gamut file");
  cmd->callback([a, &g] {
    if (fs::exists(a->out) && !a->overwrite) throw Error(a->out + ": already exists; pass --overwrite to replace it");
    a->options.basis.seed = g.seed;
    a->options.interpolation.space = gamut::ink_space_from_string(a->ink_space, "--ink-space");
    const auto [lo, hi] = parse_int_range(a->terms_range, 1, 16, "--terms-range");
    if (a->terms == "auto")
      a->options.basis.size_rule = gamut::BasisSizeRule{.min_terms = lo, .max_terms = hi};
    else
      a->options.basis.terms = std::stoi(a->terms);  // checked by the option's validator
    const gamut::GamutInput in = gamut::read_measurements(a->measurements, a->options);
    info(g, "read " + std::to_string(in.inks.size()) + " combinations (skipped " +
                std::to_string(in.provenance.value("skipped_flagged", 0)) + " flagged, " +
                std::to_string(in.provenance.value("skipped_controls", 0)) + " control tiles)");
    ProgressBar bar(g, "basis fit");
    a->options.basis.progress = [&](std::size_t done, std::size_t total) { bar.update(done, total); };
    const gamut::Gamut gm = gamut::build_gamut(in, a->options);
    bar.finish();
    gamut::write_gamut(a->out, gm, a->overwrite);
    const auto& s = gm.data().fit;
    if (!s.size_choice.empty()) info(g, "basis size: " + s.size_choice);
    char line[320];
    std::snprintf(line, sizeof line,
                  "wrote %s: %zu basis BRDFs; fit error mean %.2f%%, 95th %.2f%%, max %.2f%% (%s); %zu lookup entries",
                  a->out.c_str(), gm.data().basis.size(), 100 * s.mean_error, 100 * s.p95_error, 100 * s.max_error,
                  s.termination.c_str(), gm.lookup().size());
    info(g, line);
  });
}

void add_info(CLI::App& parent, const GlobalOptions&) {
  auto file = std::make_shared<std::string>();
  CLI::App* cmd = parent.add_subcommand("info", "describe a gamut file");
  cmd->add_option("gamut", *file, "gamut file")->required();
  cmd->callback([file] {
    const gamut::Gamut gm = gamut::read_gamut(*file);
    const gamut::GamutData& d = gm.data();
    std::string inks;
    for (const auto& c : d.channels) inks += (inks.empty() ? "" : ",") + c;
    std::printf("gamut %s: inks %s, %zu measured combinations, %zu lookup entries (%d levels per channel)\n",
                file->c_str(), inks.c_str(), d.measured_inks.size(), gm.lookup().size(), d.options.lut_levels);
    std::printf("basis fit: error mean %.2f%%, 95th %.2f%%, max %.2f%%; %s after %d rounds\n", 100 * d.fit.mean_error,
                100 * d.fit.p95_error, 100 * d.fit.max_error, d.fit.termination.c_str(), d.fit.refine_rounds);
    if (const auto& rule = d.options.basis.size_rule) {
      std::printf(
          "basis size: %s (rule: sizes %d to %d, growing until a mean of at most %.2f%%; without one, the smallest "
          "within %.2f points of the largest)\n",
          d.fit.size_choice.c_str(), rule->min_terms, rule->max_terms, 100 * rule->enough, 100 * rule->within);
      std::printf("%-6s %9s %9s %9s %7s\n", "N_m", "mean", "95th", "max", "rounds");
      for (const gamut::BasisSizePoint& p : d.fit.size_curve)
        std::printf("%-6d %8.2f%% %8.2f%% %8.2f%% %7d%s\n", p.terms, 100 * p.mean_error, 100 * p.p95_error,
                    100 * p.max_error, p.refine_rounds, p.terms == int(d.basis.size()) ? "  <- chosen" : "");
    } else {
      std::printf("basis size: N_m = %zu, fixed (gamut build --terms)\n", d.basis.size());
    }
    std::printf("%-4s %-26s %-26s %8s %6s\n", "term", "kd (R,G,B)", "ks (R,G,B)", "alpha", "f0");
    for (std::size_t m = 0; m < d.basis.size(); ++m) {
      const CookTorrance& b = d.basis[m];
      std::printf("%-4zu %.4f %.4f %.4f     %.4f %.4f %.4f     %8.4f %6.3f\n", m + 1, b.kd[0], b.kd[1], b.kd[2],
                  b.ks[0], b.ks[1], b.ks[2], b.alpha, b.f0);
    }
    std::printf("interpolation: K = %d, regularization %g, in %s space\n", d.options.interpolation.neighbours,
                d.options.interpolation.regularization, gamut::to_string(d.options.interpolation.space).c_str());
    if (d.options.interpolation.space == gamut::InkSpace::tone)
      for (std::size_t c = 0; c < d.channels.size(); ++c) {
        const gamut::ToneCurve& t = gm.interpolation().tone_curves()[c];
        std::printf("tone curve %s:", d.channels[c].c_str());
        for (std::size_t k = 0; k < t.coverage().size(); ++k)
          std::printf(" %d:%.3f", int(std::lround(255 * t.coverage()[k])), t.linearised()[k]);
        std::printf("\n");
      }
    std::printf("provenance: %s\n", d.provenance.dump().c_str());
  });
}

void add_query(CLI::App& parent, const GlobalOptions&) {
  struct Args {
    std::string file, weights, ink;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = parent.add_subcommand(
      "query", "the printable ink combination for basis weights, or the weights of an ink combination");
  cmd->add_option("gamut", a->file, "gamut file")->required();
  auto* w =
      cmd->add_option("--weights", a->weights, "desired basis weights w1,...,wN: prints the closest printable inks");
  auto* i = cmd->add_option("--ink", a->ink, "ink values 0..255 per channel: prints the combination's basis weights");
  w->excludes(i);
  cmd->callback([a] {
    if (a->weights.empty() == a->ink.empty()) throw UsageError("give one of --weights or --ink");
    const gamut::Gamut gm = gamut::read_gamut(a->file);
    const gamut::GamutData& d = gm.data();
    if (!a->weights.empty()) {
      const std::vector<double> v = parse_numbers(a->weights, d.basis.size(), "--weights");
      const gamut::InkMatch m = gm.lookup().query(Eigen::Map<const Eigen::VectorXd>(v.data(), Eigen::Index(v.size())));
      std::printf("ink %s\nweights %s\nrelative error %.4f%%\n", format_ink(m.ink).c_str(),
                  format_weights(m.weights).c_str(), 100 * m.error);
    } else {
      const std::vector<double> v = parse_numbers(a->ink, d.channels.size(), "--ink");
      gamut::InkValues ink;
      for (double x : v) {
        if (x < 0 || x > 255 || x != std::floor(x)) throw UsageError("--ink: values must be integers 0..255");
        ink.push_back(std::uint8_t(x));
      }
      const gamut::InterpolatedWeights r = gm.weights_of(ink);
      std::printf("weights %s\nfrom measured", format_weights(r.weights).c_str());
      for (std::size_t k = 0; k < r.neighbours.size(); ++k)
        std::printf(" %s (%.3f)", format_ink(d.measured_inks[std::size_t(r.neighbours[k])]).c_str(), r.coefficients[k]);
      std::printf("\n");
    }
  });
}

void add_plot(CLI::App& parent, const GlobalOptions& g) {
  struct Args {
    std::string file, out;
    bool overwrite = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd =
      parent.add_subcommand("plot",
                            "pictures of a gamut: gamut.png (isotropic gamut), basis.png (basis slices) and, when N_m "
                            "was chosen from the data, basis_sizes.png (fit error against N_m)");
  cmd->add_option("gamut", a->file, "gamut file")->required();
  cmd->add_option("--out", a->out, "output folder")->required();
  cmd->add_flag("--overwrite", a->overwrite, "replace an existing output folder");
  cmd->callback([a, &g] {
    const gamut::Gamut gm = gamut::read_gamut(a->file);
    write_directory_atomically(a->out, a->overwrite, [&](const fs::path& tmp) {
      write_png(tmp / "gamut.png", gamut::plot_isotropic_gamut(gm));
      write_png(tmp / "basis.png", gamut::plot_basis(gm));
      if (!gm.data().fit.size_curve.empty()) write_png(tmp / "basis_sizes.png", gamut::plot_basis_sizes(gm));
    });
    info(g, "wrote " + a->out + "/gamut.png, basis.png" +
                (gm.data().fit.size_curve.empty() ? " (N_m was fixed: no basis_sizes.png)" : " and basis_sizes.png"));
  });
}

}  // namespace

void add_gamut_commands(CLI::App& app, const GlobalOptions& g) {
  CLI::App* cmd = app.add_subcommand("gamut", "the printer's BRDF gamut: basis, interpolation, lookup");
  cmd->require_subcommand(1);
  add_build(*cmd, g);
  add_info(*cmd, g);
  add_query(*cmd, g);
  add_plot(*cmd, g);
}

}  // namespace biscale::cli
