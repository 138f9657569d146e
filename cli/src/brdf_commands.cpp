// biscale brdf eval | slice | error | bake
#include <cstdio>
#include <filesystem>

#include "biscale/core/brdf.hpp"
#include "biscale/core/brdf_error.hpp"
#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace biscale::cli {
namespace {

constexpr const char* kBrdfHelp =
    "BRDF: inline JSON ('{\"model\":\"cook-torrance\",\"kd\":0.1,\"ks\":0.5,\"alpha\":0.2,\"f0\":0.9}'), "
    "or a .json spec, RGL .bsdf, MERL .binary or tabulated .exr file";

ThetaPhiGrid parse_grid(const std::string& text) {
  const auto [t, p] = parse_size(text, "--grid");
  return {t, p};
}

void add_eval(CLI::App& brdf, const GlobalOptions&) {
  struct Args {
    std::string brdf;
    std::vector<std::string> at;
    bool degrees = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = brdf.add_subcommand("eval", "evaluate a BRDF at given direction pairs");
  cmd->add_option("--brdf", args->brdf, kBrdfHelp)->required();
  cmd->add_option("--at", args->at, "THETA_I,PHI_I,THETA_O,PHI_O (repeatable); radians unless --degrees")
      ->required()
      ->take_all();
  cmd->add_flag("--degrees", args->degrees, "angles in degrees");
  cmd->callback([args] {
    std::vector<std::vector<double>> angles;
    for (const std::string& at : args->at) angles.push_back(parse_numbers(at, 4, "--at"));
    std::vector<std::pair<Vec3, Vec3>> pairs;
    for (const auto& v : angles)
      pairs.emplace_back(direction_from_angles(v[0], v[1], args->degrees, "--at (incident)"),
                         direction_from_angles(v[2], v[3], args->degrees, "--at (outgoing)"));
    const Brdf b = load_brdf(args->brdf);
    std::printf("# %s BRDF, rho in 1/sr (linear RGB, no cosine); angles in %s\n", b.kind().c_str(),
                args->degrees ? "degrees" : "radians");
    std::printf("%-10s %-10s %-10s %-10s %-12s %-12s %-12s\n", "theta_i", "phi_i", "theta_o", "phi_o", "R", "G", "B");
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      const auto& v = angles[k];
      const Rgb rho = b.eval(pairs[k].first, pairs[k].second);
      std::printf("%-10g %-10g %-10g %-10g %-12.6g %-12.6g %-12.6g\n", v[0], v[1], v[2], v[3], rho[0], rho[1], rho[2]);
    }
  });
}

void add_slice(CLI::App& brdf, const GlobalOptions& g) {
  struct Args {
    std::string brdf, view = "0,0", out;
    bool degrees = false;
    int size = 256;
    double exposure = 0.0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = brdf.add_subcommand(
      "slice", "image of rho cos(theta_i) for a fixed view over all light directions (paper Figs. 3, 9)");
  cmd->add_option("--brdf", args->brdf, kBrdfHelp)->required();
  cmd->add_option("--view", args->view, "view direction THETA,PHI (0,0: top view)");
  cmd->add_flag("--degrees", args->degrees, "angles in degrees");
  cmd->add_option("--size", args->size, "image size in pixels")->check(CLI::Range(2, 8192));
  cmd->add_option("--exposure", args->exposure, "PNG exposure (default: 99th percentile to white)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", args->out, "output directory (slice.exr, slice.png)")->required();
  cmd->callback([args, &g] {
    const Vec3 wo = parse_direction(args->view, args->degrees, "--view");
    const Brdf b = load_brdf(args->brdf);
    const ImageF image =
        render_slice([&](const Vec3& wi, const Vec3& o) { return b.eval_cosine(wi, o); }, wo, args->size);
    const fs::path out(args->out);
    write_exr(
        out / "slice.exr", image, {"R", "G", "B"},
        {{"biscale.content", "rho(wi, wo) cos(theta_i), orthographic hemisphere of wi"}, {"biscale.brdf", args->brdf}});
    const double exposure = args->exposure > 0 ? args->exposure : auto_exposure(image);
    write_png(out / "slice.png", image, exposure);
    info(g, "wrote " + (out / "slice.exr").string() + " and " + (out / "slice.png").string() + " (exposure " +
                std::to_string(exposure) + ")");
  });
}

void add_error(CLI::App& brdf, const GlobalOptions&) {
  struct Args {
    std::string target, approx, grid = "10x40";
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = brdf.add_subcommand("error", "relative BRDF error (Ngan et al. 2005, cosine-weighted)");
  cmd->add_option("--target", args->target, kBrdfHelp)->required();
  cmd->add_option("--approx", args->approx, "the BRDF compared with the target (same forms)")->required();
  cmd->add_option("--grid", args->grid, "THETAxPHI samples per direction (the paper's)");
  cmd->callback([args] {
    const ThetaPhiGrid grid = parse_grid(args->grid);
    grid.validate("--grid");
    const AngularDomain domain = AngularDomain::from_grid(grid);
    const double e = relative_brdf_error(load_brdf(args->target), load_brdf(args->approx), domain);
    std::printf("relative error: %.4f%% (%d x %d x %d x %d samples)\n", 100.0 * e, grid.n_theta, grid.n_phi,
                grid.n_theta, grid.n_phi);
  });
}

void add_bake(CLI::App& brdf, const GlobalOptions& g) {
  struct Args {
    std::string brdf, grid = "10x40", out;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = brdf.add_subcommand("bake", "tabulate a BRDF on a (theta, phi) grid (tabulated .exr)");
  cmd->add_option("--brdf", args->brdf, kBrdfHelp)->required();
  cmd->add_option("--grid", args->grid, "THETAxPHI samples per direction");
  cmd->add_option("--out", args->out, "output file (.exr)")->required();
  cmd->callback([args, &g] {
    const ThetaPhiGrid grid = parse_grid(args->grid);
    grid.validate("--grid");
    if (fs::path(args->out).extension() != ".exr") throw UsageError("--out: the tabulated BRDF file must end in .exr");
    const Brdf b = load_brdf(args->brdf);
    TabulatedBrdf::bake([&](const Vec3& wi, const Vec3& wo) { return b.eval(wi, wo); }, grid, grid).write(args->out);
    info(g, "wrote " + args->out);
  });
}

}  // namespace

void add_brdf_commands(CLI::App& app, const GlobalOptions& g) {
  CLI::App* brdf = app.add_subcommand("brdf", "evaluate, picture, compare and tabulate BRDFs");
  brdf->require_subcommand(1);
  add_eval(*brdf, g);
  add_slice(*brdf, g);
  add_error(*brdf, g);
  add_bake(*brdf, g);
}

}  // namespace biscale::cli
