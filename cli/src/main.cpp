// biscale: the command-line program. Each command lives in a *_commands.cpp
// file; this one sets up the shared options and turns errors into one line on
// stderr and an exit code (2: usage, 1: failure).
#include <tbb/global_control.h>

#include <memory>
#include <new>

#include "biscale/core/error.hpp"
#include "cli_util.hpp"

int main(int argc, char** argv) {
  using namespace biscale::cli;
  GlobalOptions global;
  CLI::App app{"biscale: bi-scale appearance fabrication toolkit", "biscale"};
  app.require_subcommand(1);
  // --help shows every option's default, read from the variable it sets
  // (subcommands inherit this).
  app.option_defaults()->always_capture_default();
  app.add_option("--threads", global.threads, "worker threads (0: all cores)")->check(CLI::NonNegativeNumber);
  app.add_flag("-q,--quiet", global.quiet, "print only results, errors and warnings");
  app.add_option("--seed", global.seed, "seed of every randomized step");
  app.fallthrough();

  std::unique_ptr<tbb::global_control> threads;
  app.parse_complete_callback([&] {
    if (global.threads > 0)
      threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      std::size_t(global.threads));
  });

  app.add_subcommand("version", "print the version")->callback([] {
    std::cout << "biscale " << BISCALE_VERSION << '\n';
  });
  add_brdf_commands(app, global);
  add_svbrdf_commands(app, global);
  add_chart_commands(app, global);
  add_capture_commands(app, global);
  add_reconstruct_commands(app, global);
  add_gamut_commands(app, global);
  add_map_commands(app, global);
  add_print_commands(app, global);
  add_render_commands(app, global);
  add_report_commands(app, global);
  require_finite_numbers(app);

  // The command that failed, for pointing at its --help.
  auto command_path = [&] {
    std::string path = "biscale";
    for (const CLI::App* sub = &app; sub;) {
      const auto subs = sub->get_subcommands();
      sub = subs.empty() ? nullptr : subs.front();
      if (sub) path += " " + sub->get_name();
    }
    return path;
  };

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::cerr << "biscale: usage error: " << e.what() << " (see '" << command_path() << " --help')\n";
    return 2;
  } catch (const ExitRequest& e) {
    std::cerr << "biscale: " << e.what() << '\n';
    return e.code();
  } catch (const UsageError& e) {
    std::cerr << "biscale: usage error: " << e.what() << " (see '" << command_path() << " --help')\n";
    return 2;
  } catch (const biscale::Error& e) {
    std::cerr << "biscale: error: " << e.what() << '\n';
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "biscale: error: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "biscale: internal error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
