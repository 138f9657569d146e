// biscale capture, biscale calibrate response | camera | pose
#include <csignal>
#include <filesystem>
#include <optional>

#include "biscale/capture/aravis_camera.hpp"
#include "biscale/capture/camera_calibration.hpp"
#include "biscale/capture/hdr.hpp"
#include "biscale/capture/light_stages.hpp"
#include "biscale/capture/open_devices.hpp"
#include "biscale/capture/session.hpp"
#include "biscale/capture/v4l2_camera.hpp"
#include "biscale/capture/virtual_lab.hpp"
#include "biscale/charts/ink_chart.hpp"
#include "biscale/core/brdf_slice.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/provenance.hpp"
#include "biscale/reconstruct/registration.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace biscale::cli {
namespace {

using namespace biscale::capture;

// Set by SIGINT / SIGTERM; the session stops cleanly after the current frame.
std::atomic<bool> g_interrupted{false};
extern "C" void on_signal(int) { g_interrupted.store(true); }

// --interfaces: a comma-separated subset of gige, usb3, fake.
const CLI::Validator kInterfaces(
    [](std::string& v) -> std::string {
      try {
        AravisInterfaces::parse(v);
        return {};
      } catch (const Error& e) {
        return e.what();
      }
    },
    "gige,usb3,fake");

void add_capture(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::string rig, camera = "virtual", stage = "virtual", stage_command, chart, out;
    std::string interfaces = "gige,usb3", pixel_format, trigger = "software";
    double gain = -1.0;
    double stage_timeout = 120.0;
    bool resume = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("capture", "run (or --resume) a linear-light-source capture session");
  cmd->add_option("--rig", a->rig, "rig.json: camera, pose, light, trajectory, exposures")->required();
  cmd->add_option("--camera", a->camera,
                  "camera: virtual (the virtual lab), v4l2:/dev/videoN or aravis:ID (see 'biscale cameras')");
  cmd->add_option("--interfaces", a->interfaces, "Aravis interfaces to search: gige,usb3,fake")->check(kInterfaces);
  cmd->add_option("--pixel-format", a->pixel_format, "Aravis pixel format (Mono8, Mono16, RGB8, Bayer..8)");
  cmd->add_option("--gain", a->gain, "Aravis gain (default: as the camera is set)");
  cmd->add_option("--trigger", a->trigger, "Aravis trigger: software (default) or a line, e.g. Line1");
  cmd->add_option("--stage", a->stage,
                  "light stage: virtual, command (runs --stage-command per position) or manual (waits for Enter); "
                  "with the virtual camera, command and manual run before the virtual stage (a dry run)")
      ->check(CLI::IsMember({"virtual", "command", "manual"}));
  cmd->add_option("--stage-command", a->stage_command,
                  "command template for --stage command, with {step}, {x}, {y}, {z} (mm), e.g. 'stagectl --y {y}'");
  cmd->add_option("--stage-timeout", a->stage_timeout, "seconds a stage command may take")->check(CLI::PositiveNumber);
  cmd->add_option("--chart", a->chart, "chart.json of the printed chart (the virtual lab renders it)");
  cmd->add_option("--out", a->out, "session folder")->required();
  cmd->add_flag("--resume", a->resume, "continue an interrupted session from its last complete frame");
  cmd->callback([a, &g] {
    const Rig rig = read_rig(a->rig);
    if (a->stage == "command" && a->stage_command.empty())
      throw UsageError("--stage command: give the command with --stage-command");
    const CommandStageOptions command{a->stage_command, a->stage_timeout};
    SessionOptions options;
    options.out = a->out;
    options.resume = a->resume;
    options.context = {{"seed", g.seed}};
    std::unique_ptr<Camera> camera;
    std::unique_ptr<LightStage> stage;
    std::optional<CameraResponse> response;
    std::optional<VirtualRig> v;
    if (is_real_camera(a->camera)) {
      if (a->stage == "virtual")
        throw UsageError("--stage: a real camera needs a real stage, --stage command or --stage manual");
      const OpenCameraOptions camera_options{AravisInterfaces::parse(a->interfaces), a->pixel_format, a->gain,
                                             a->trigger};
      as_usage([&] { camera_options.validate(); });
      camera = open_camera(a->camera, rig.camera, camera_options);
      response = load_response(rig.camera.response, rig.directory, a->rig + ": camera: response");
      stage = open_stage(a->stage, command, nullptr);
      if (!a->chart.empty()) options.context["chart"] = fs::absolute(a->chart).lexically_normal().string();
    } else if (a->camera == "virtual") {
      if (a->chart.empty())
        throw UsageError("--chart: the virtual camera needs the chart.json of the chart it renders");
      const charts::InkChart chart = charts::read_chart_manifest(a->chart);
      info(g, "preparing the virtual lab (" + std::to_string(rig.camera.width) + " x " +
                  std::to_string(rig.camera.height) + " px, " + std::to_string(rig.positions.size()) + " positions)");
      v = make_virtual_rig(rig, chart, g.seed, a->rig);
      stage = std::move(v->stage);
      if (a->stage != "virtual") stage = open_stage(a->stage, command, std::move(stage));  // a dry run of the stage
      options.context["chart"] = fs::absolute(a->chart).lexically_normal().string();
      options.context["inks"] = fs::absolute(v->settings.inks).lexically_normal().string();
      options.virtual_truth = v->lab->truth();
    } else {
      throw UsageError("--camera: unknown backend '" + a->camera +
                       "'; this build has: virtual, v4l2:/dev/videoN, aravis:ID");
    }
    Camera& cam = v ? static_cast<Camera&>(*v->camera) : *camera;
    const CameraResponse& resp = v ? v->response : *response;
    options.cancel = &g_interrupted;
    ProgressBar bar(g, "capture");
    options.progress = [&](std::size_t done, std::size_t total) { bar.update(done, total); };
    g_interrupted = false;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const SessionResult result = run_session(rig, resp, cam, *stage, options);
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    bar.finish();
    if (result.status == SessionStatus::interrupted)
      throw ExitRequest(130, "interrupted: " + std::to_string(result.frames_done) + " of " +
                                 std::to_string(rig.positions.size()) +
                                 " frames are complete; continue with the same command and --resume");
    // A picture to look at: the middle frame, exposed for its diffuse parts.
    const SessionFrame frame = read_session_frame(read_session(a->out).frames[rig.positions.size() / 2].file);
    write_png(fs::path(a->out) / "preview.png", frame.radiance, auto_exposure(frame.radiance));
    info(g, "session complete: " + std::to_string(rig.positions.size()) + " frames in " + a->out + " (" +
                std::to_string(result.frames_taken) + " taken now); preview.png shows frame " +
                std::to_string(rig.positions.size() / 2));
  });
}

// biscale calibrate camera | pose: the rig's intrinsics and camera pose.
void add_calibrate_geometry(CLI::App& calibrate, const GlobalOptions& g) {
  struct CameraArgs {
    std::string rig, board = "9x6", target = "checkerboard", out;
    std::vector<std::string> images;
    double square_mm = 0.0, marker_mm = 0.0;
  };
  auto a = std::make_shared<CameraArgs>();
  CLI::App* cam =
      calibrate.add_subcommand("camera", "intrinsics and lens distortion from checkerboard or ChArUco pictures");
  cam->add_option("--rig", a->rig, "rig.json whose camera is calibrated")->required();
  cam->add_option("--images", a->images, "pictures of a flat checkerboard in different poses (at least 3)")
      ->required()
      ->take_all();
  cam->add_option("--target", a->target, "checkerboard (default) or charuco (ArUco DICT_4X4_50 markers)")
      ->check(CLI::IsMember({"checkerboard", "charuco"}));
  cam->add_option("--board", a->board, "checkerboard: inner corners per row x per column; charuco: squares x by y");
  cam->add_option("--marker-mm", a->marker_mm, "charuco: side of the markers in millimetres");
  cam->add_option("--square-mm", a->square_mm, "side of one square in millimetres")
      ->required()
      ->check(CLI::PositiveNumber);
  cam->add_option("--out", a->out, "rig.json to write, with the calibrated camera")->required();
  cam->callback([a, &g] {
    const auto [cols, rows] = parse_size(a->board, "--board");
    Rig rig = read_rig(a->rig);
    std::vector<std::pair<std::string, ImageF>> images;
    for (const std::string& f : a->images) images.emplace_back(f, read_picture(f));
    const bool charuco = a->target == "charuco";
    if (charuco && !(a->marker_mm > 0)) throw UsageError("--marker-mm: required with --target charuco");
    const CameraCalibration c =
        calibrate_camera(images,
                         {charuco ? CalibrationTarget::Kind::charuco : CalibrationTarget::Kind::checkerboard, cols,
                          rows, a->square_mm, a->marker_mm},
                         rig.camera);
    for (const std::string& r : c.rejected) warn("the board was not found in " + r + "; left out");
    rig.camera = c.camera;
    rig.camera.calibration = {{"target", a->target + " " + a->board + ", " + std::to_string(a->square_mm) + " mm"},
                              {"views", c.used},
                              {"reprojection_rms_px", c.rms_px},
                              {"date", utc_timestamp()}};
    rig.validate(a->out);
    json_util::write_file(a->out, rig_to_json(rig));
    char line[256];
    std::snprintf(line, sizeof line,
                  "wrote %s: fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f; rms %.3f px over %zu views",
                  a->out.c_str(), c.camera.fx, c.camera.fy, c.camera.cx, c.camera.cy, c.camera.distortion[0],
                  c.camera.distortion[1], c.rms_px, c.used.size());
    info(g, line);
  });

  struct PoseArgs {
    std::string rig, chart, image, out;
  };
  auto p = std::make_shared<PoseArgs>();
  CLI::App* pose = calibrate.add_subcommand("pose", "the camera's pose from one picture of the chart's fiducials");
  pose->add_option("--rig", p->rig, "rig.json with calibrated intrinsics")->required();
  pose->add_option("--chart", p->chart, "chart.json of the chart in the picture")->required();
  pose->add_option("--image", p->image, "picture of the chart where the sample will lie")->required();
  pose->add_option("--out", p->out, "rig.json to write, with the camera pose")->required();
  pose->callback([p, &g] {
    Rig rig = read_rig(p->rig);
    const charts::InkChart chart = charts::read_chart_manifest(p->chart);
    const reconstruct::ChartPose cp = reconstruct::register_chart(rig, chart, read_picture(p->image), p->image);
    // The rig's world frame is the chart's: the chart-to-camera transform is the pose.
    rig.pose.rotation = cp.chart_to_camera_rotation;
    rig.pose.translation = cp.chart_to_camera_translation;
    rig.validate(p->out);
    json_util::write_file(p->out, rig_to_json(rig));
    const Vec3 c = rig.pose.centre();
    char line[256];
    std::snprintf(line, sizeof line, "wrote %s: camera at (%.1f, %.1f, %.1f) mm; %zu markers, reprojection rms %.3f px",
                  p->out.c_str(), c.x(), c.y(), c.z(), cp.detection.found_ids.size(), cp.reprojection_rms_px);
    info(g, line);
  });
}

void add_calibrate(CLI::App& app, const GlobalOptions& g) {
  struct Args {
    std::vector<std::string> images;
    std::string exposures, out;
    ResponseCalibrationOptions options;
  };
  auto a = std::make_shared<Args>();
  CLI::App* calibrate = app.add_subcommand("calibrate", "calibrate the camera");
  calibrate->require_subcommand(1);
  CLI::App* cmd = calibrate->add_subcommand("response", "camera response from an exposure stack (Debevec & Malik)");
  cmd->add_option("--images", a->images, "frames of a static scene, one per exposure (8/16-bit PNG or TIFF)")
      ->required()
      ->take_all();
  cmd->add_option("--exposures", a->exposures, "their exposure times in seconds, comma-separated")->required();
  cmd->add_option("--levels", a->options.levels, "raw value bins of the solve")->capture_default_str();
  cmd->add_option("--smoothness", a->options.smoothness, "weight of the smoothness term")->capture_default_str();
  cmd->add_option("--out", a->out, "response.json")->required();
  cmd->callback([a, &g] {
    as_usage([&] { a->options.validate(); });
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
    const CameraResponse r = calibrate_response(stack, a->options);
    json_util::write_file(a->out, r.to_json());
    info(g, "wrote " + a->out);
  });
  add_calibrate_geometry(*calibrate, g);
}

void add_cameras(CLI::App& app) {
  auto interfaces = std::make_shared<std::string>("gige,usb3");
  CLI::App* cmd = app.add_subcommand("cameras", "list the cameras this machine can capture with");
  cmd->add_option("--interfaces", *interfaces,
                  "Aravis interfaces to search: gige,usb3,fake (GigE discovery broadcasts)")
      ->check(kInterfaces);
  cmd->callback([interfaces] {
    configure_aravis_interfaces(AravisInterfaces::parse(*interfaces));
    std::printf("%-24s %s\n", "virtual", "the virtual lab (renders a chart; needs --chart)");
    const auto io = libv4l2_io();
    std::vector<CameraListing> found = list_v4l2_cameras(*io);
    for (const CameraListing& c : list_aravis_cameras()) found.push_back(c);
    for (const CameraListing& c : found) std::printf("%-24s %s\n", c.id.c_str(), c.description.c_str());
    if (found.empty()) std::printf("(no V4L2 devices in /dev and no Aravis cameras on %s)\n", interfaces->c_str());
  });
}

}  // namespace

void add_capture_commands(CLI::App& app, const GlobalOptions& g) {
  add_capture(app, g);
  add_cameras(app);
  add_calibrate(app, g);
}

}  // namespace biscale::cli
