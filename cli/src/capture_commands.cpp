// biscale capture, biscale calibrate response
#include <csignal>
#include <filesystem>

#include "biscale/capture/hdr.hpp"
#include "biscale/capture/session.hpp"
#include "biscale/capture/virtual_lab.hpp"
#include "biscale/charts/ink_chart.hpp"
#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace biscale::cli {
namespace {

using namespace biscale::capture;

// Set by SIGINT / SIGTERM; the session stops cleanly after the current frame.
std::atomic<bool> g_interrupted{false};
extern "C" void on_signal(int) { g_interrupted.store(true); }

void add_capture(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::string rig, camera = "virtual", chart, out;
    bool resume = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("capture", "run (or --resume) a linear-light-source capture session");
  cmd->add_option("--rig", a->rig, "rig.json: camera, pose, light, trajectory, exposures")->required();
  cmd->add_option("--camera", a->camera, "camera backend: virtual (the virtual lab)");
  cmd->add_option("--chart", a->chart, "chart.json of the printed chart (the virtual lab renders it)");
  cmd->add_option("--out", a->out, "session folder")->required();
  cmd->add_flag("--resume", a->resume, "continue an interrupted session from its last complete frame");
  cmd->callback([a, &g] {
    const Rig rig = read_rig(a->rig);
    if (a->camera != "virtual")
      throw UsageError("--camera: unknown backend '" + a->camera +
                       "'; this build has: virtual (real Aravis and V4L2 cameras are not implemented yet)");
    if (a->chart.empty()) throw UsageError("--chart: the virtual camera needs the chart.json of the chart it renders");
    const charts::InkChart chart = charts::read_chart_manifest(a->chart);
    info(g, "preparing the virtual lab (" + std::to_string(rig.camera.width) + " x " +
                std::to_string(rig.camera.height) + " px, " + std::to_string(rig.positions.size()) + " positions)");
    const VirtualRig v = make_virtual_rig(rig, chart, g.seed, a->rig);

    SessionOptions options;
    options.out = a->out;
    options.resume = a->resume;
    options.context = {{"chart", fs::absolute(a->chart).lexically_normal().string()},
                       {"seed", g.seed},
                       {"inks", fs::absolute(v.settings.inks).lexically_normal().string()}};
    options.virtual_truth = v.lab->truth();
    options.cancel = &g_interrupted;
    ProgressBar bar(g, "capture");
    options.progress = [&](std::size_t done, std::size_t total) { bar.update(done, total); };
    g_interrupted = false;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const SessionResult result = run_session(rig, v.response, *v.camera, *v.stage, options);
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    bar.finish();
    if (result.status == SessionStatus::interrupted)
      throw ExitRequest(130, "interrupted: " + std::to_string(result.frames_done) + " of " +
                                 std::to_string(rig.positions.size()) +
                                 " frames are complete; continue with the same command and --resume");
    // A picture to look at: the middle frame, exposed for its diffuse parts.
    const fs::path middle =
        fs::path(a->out) / "frames" /
        fs::path(json_util::parse_file(fs::path(a->out) / "session.json")["frames"][rig.positions.size() / 2]["file"]
                     .get<std::string>())
            .filename();
    const SessionFrame frame = read_session_frame(middle);
    write_png(fs::path(a->out) / "preview.png", frame.radiance, auto_exposure(frame.radiance));
    info(g, "session complete: " + std::to_string(rig.positions.size()) + " frames in " + a->out + " (" +
                std::to_string(result.frames_taken) + " taken now); preview.png shows frame " +
                std::to_string(rig.positions.size() / 2));
  });
}

void add_calibrate(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::vector<std::string> images;
    std::string exposures, out;
    int levels = 256;
    double smoothness = 50.0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* calibrate = app.add_subcommand("calibrate", "calibrate the camera");
  calibrate->require_subcommand(1);
  CLI::App* cmd = calibrate->add_subcommand("response", "camera response from an exposure stack (Debevec & Malik)");
  cmd->add_option("--images", a->images, "frames of a static scene, one per exposure (8/16-bit PNG or TIFF)")
      ->required()
      ->take_all();
  cmd->add_option("--exposures", a->exposures, "their exposure times in seconds, comma-separated")->required();
  cmd->add_option("--levels", a->levels, "raw value bins of the solve (default 256)");
  cmd->add_option("--smoothness", a->smoothness, "weight of the smoothness term (default 50)");
  cmd->add_option("--out", a->out, "response.json")->required();
  cmd->callback([a, &g] {
    const auto exposures = parse_numbers(a->exposures, a->images.size(), "--exposures");
    std::vector<RawFrame> stack;
    for (std::size_t k = 0; k < a->images.size(); ++k) {
      const ImageF picture = read_picture(a->images[k]);
      if (picture.channels != 3 && picture.channels != 1) throw Error(a->images[k] + ": expected an RGB or grey image");
      RawFrame f;
      f.bit_depth = 16;
      f.exposure_s = exposures[k];
      f.pixels = Image<std::uint16_t>(picture.width, picture.height, 3);
      for (int y = 0; y < picture.height; ++y)
        for (int x = 0; x < picture.width; ++x)
          for (int c = 0; c < 3; ++c)
            f.pixels.at(x, y, c) =
                std::uint16_t(std::lround(picture.at(x, y, picture.channels == 3 ? c : 0) * 65535.0));
      stack.push_back(std::move(f));
    }
    const CameraResponse r = calibrate_response(stack, a->levels, a->smoothness);
    json_util::write_file(a->out, r.to_json());
    info(g, "wrote " + a->out);
  });
}

}  // namespace

void add_capture_commands(CLI::App& app, const GlobalOptions& g) {
  add_capture(app, g);
  add_calibrate(app, g);
}

}  // namespace biscale::cli
