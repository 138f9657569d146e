#include "biscale/capture/session.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdio>
#include <fstream>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace biscale::capture {
namespace {

constexpr const char* kFormat = "biscale-capture-session";
constexpr const char* kFrameFormat = "biscale-capture-frame";
constexpr int kVersion = 1;

std::string frame_name(std::size_t k) {
  std::string digits = std::to_string(k);
  return "frames/frame_" + std::string(digits.size() < 5 ? 5 - digits.size() : 0, '0') + digits + ".exr";
}

std::string mib(std::uintmax_t bytes) { return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB"; }

void check_writable(const fs::path& dir) {
  const fs::path probe = dir / ".write-probe";
  std::ofstream out(probe);
  out << "ok";
  out.close();
  std::error_code ec;
  const bool ok = bool(out) && fs::exists(probe, ec);
  fs::remove(probe, ec);
  if (!ok) throw Error(dir.string() + ": cannot write to the session folder (permissions? read-only file system?)");
}

}  // namespace

Session read_session(const fs::path& dir) {
  const fs::path path = dir / "session.json";
  if (!fs::exists(path)) throw Error(dir.string() + ": not a capture session (no session.json)");
  const json m = json_util::parse_file(path);
  const std::string where = path.string();
  json_util::require_format(m, kFormat, kVersion, where);
  Session s;
  s.dir = dir;
  s.rig = rig_from_json(json_util::require(m, "rig", where), where + ": rig");
  s.camera_id = json_util::get_string(json_util::require(m, "camera", where), "id", where + ": camera");
  s.status = json_util::get_string(m, "status", where);
  if (s.status != "complete" && s.status != "in-progress" && s.status != "interrupted")
    throw Error(where + ": status: '" + s.status + "', expected complete, in-progress or interrupted");
  if (const auto it = m.find("context"); it != m.end()) s.context = *it;
  const json& frames = json_util::require(m, "frames", where);
  if (!frames.is_array()) throw Error(where + ": frames: expected an array");
  if (frames.size() > s.rig.positions.size())
    throw Error(where + ": frames: " + std::to_string(frames.size()) + " frames for the rig's " +
                std::to_string(s.rig.positions.size()) + " light positions; the manifest does not match its rig");
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::string at = where + ": frames[" + std::to_string(k) + "]";
    const json& f = frames[k];
    if (json_util::get_integer(f, "index", at, 0, 1 << 30) != std::int64_t(k))
      throw Error(at + ": index: expected " + std::to_string(k) + " (frames are listed in order)");
    // A frame is a file of the session's own: a relative name that stays in the folder.
    const fs::path name = fs::path(json_util::get_string(f, "file", at)).lexically_normal();
    if (name.empty() || name.is_absolute() || name.has_root_name() || *name.begin() == "..")
      throw Error(at + ": file: '" + f["file"].get<std::string>() + "' leaves the session folder");
    SessionFrameEntry e;
    e.file = dir / name;
    const json& p = json_util::require(f, "light_position_mm", at);
    if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number())
      throw Error(at + ": light_position_mm: expected [x, y, z] in mm");
    e.light_position_mm = Vec3(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    s.frames.push_back(std::move(e));
  }
  return s;
}

void SessionOptions::validate() const {
  if (out.empty()) throw Error("SessionOptions: out (the session folder) is empty");
  hdr.validate();
  if (!context.is_object()) throw Error("SessionOptions: context must be a JSON object, not " + context.dump());
}

SessionResult run_session(const Rig& rig, const CameraResponse& response, Camera& camera, LightStage& stage,
                          const SessionOptions& options) {
  options.validate();
  rig.validate("rig");
  const fs::path& out = options.out;
  const fs::path manifest_path = out / "session.json";
  json manifest;
  std::size_t done = 0;
  if (fs::exists(out) && !fs::is_empty(out)) {
    if (!options.resume)
      throw Error(out.string() + ": already holds a session; pass --resume to continue it, or choose another folder");
    if (!fs::exists(out / "session.json"))
      throw Error(out.string() + ": not a capture session (no session.json); nothing to resume");
    const Session previous = read_session(out);  // checked; the manifest itself is extended below
    manifest = json_util::parse_file(manifest_path);
    if (manifest["rig"] != rig_to_json(rig))
      throw Error(manifest_path.string() + ": the session was captured with another rig; start a new session");
    if (manifest["context"] != options.context)
      throw Error(manifest_path.string() + ": the session was captured with other settings (" +
                  manifest["context"].dump() + "); start a new session");
    if (previous.camera_id != camera.id())
      throw Error(manifest_path.string() + ": the session was captured with camera '" + previous.camera_id +
                  "', not '" + camera.id() + "'");
    done = previous.frames.size();
    for (const SessionFrameEntry& f : previous.frames)
      if (!fs::exists(f.file))
        throw Error(f.file.string() + ": listed in session.json but missing; the session is damaged");
  } else {
    if (options.resume) throw Error(out.string() + ": no session to resume there");
    std::error_code ec;
    fs::create_directories(out / "frames", ec);
    if (ec) throw Error(out.string() + ": cannot create the session folder: " + ec.message());
    manifest = {{"format", kFormat},
                {"version", kVersion},
                {"rig", rig_to_json(rig)},
                {"context", options.context},
                {"response", response.to_json()},
                {"hdr", {{"dark", options.hdr.dark}, {"saturated", options.hdr.saturated}}},
                {"frames", json::array()}};
    manifest["camera"] = {{"id", camera.id()}, {"settings", camera.settings()}};
    manifest["stage"] = {{"id", stage.id()}};
  }
  std::error_code ec;
  fs::create_directories(out / "frames", ec);
  check_writable(out);
  // Leftovers of a frame that was being written when the session died.
  for (const auto& entry : fs::directory_iterator(out / "frames"))
    if (entry.path().filename().string().find(".tmp-") != std::string::npos) fs::remove(entry.path(), ec);

  const std::size_t total = rig.positions.size();
  const std::uintmax_t frame_bytes = std::uintmax_t(rig.camera.width) * rig.camera.height * 4 * sizeof(float);
  const std::uintmax_t needed = (total - done) * frame_bytes + (std::uintmax_t(1) << 20);
  const std::uintmax_t free = options.free_space ? options.free_space(out) : fs::space(out).available;
  if (free < needed)
    throw Error(out.string() + ": needs about " + mib(needed) + " for the remaining " + std::to_string(total - done) +
                " frames, but only " + mib(free) + " are free on its file system");
  if (!options.virtual_truth.is_null()) json_util::write_file(out / "virtual_truth.json", options.virtual_truth);

  SessionResult result;
  auto save = [&](const char* status) {
    manifest["status"] = status;
    json_util::write_file(manifest_path, manifest);
  };
  save(done == total ? "complete" : "in-progress");
  try {
    for (std::size_t step = done; step < total; ++step) {
      if (options.cancel && options.cancel->load()) {
        save("interrupted");
        result.status = SessionStatus::interrupted;
        result.frames_done = step;
        return result;
      }
      stage.move_to(step, rig.positions[step]);
      std::vector<RawFrame> bracket;
      for (double e : rig.exposures_s) {
        camera.set_exposure(e);
        bracket.push_back(camera.capture());
      }
      const HdrImage hdr = merge_hdr(bracket, response, options.hdr);
      json exposures = json::array(), stamps = json::array();
      for (const RawFrame& f : bracket) {
        exposures.push_back(f.exposure_s);
        stamps.push_back(f.timestamp_s);
      }
      const Vec3& p = rig.positions[step];
      ImageF image(hdr.radiance.width, hdr.radiance.height, 4);
      for (std::size_t k = 0; k < std::size_t(image.width) * image.height; ++k) {
        for (int c = 0; c < 3; ++c) image.data[4 * k + c] = hdr.radiance.data[3 * k + c];
        image.data[4 * k + 3] = hdr.valid.data[k];
      }
      write_exr(out / frame_name(step), image, {"R", "G", "B", "valid"},
                {{"biscale.format", kFrameFormat},
                 {"biscale.version", std::to_string(kVersion)},
                 {"biscale.frame", std::to_string(step)},
                 {"biscale.light_position_mm", json{p.x(), p.y(), p.z()}.dump()},
                 {"biscale.exposures_s", exposures.dump()},
                 {"biscale.timestamps_s", stamps.dump()},
                 {"biscale.camera", camera.id()},
                 {"biscale.units", "relative radiance: camera exposure per second (see session.json)"}},
                ExrCompression::none);
      manifest["frames"].push_back({{"index", step},
                                    {"file", frame_name(step)},
                                    {"light_position_mm", {p.x(), p.y(), p.z()}},
                                    {"exposures_s", exposures},
                                    {"timestamps_s", stamps},
                                    {"saturated_pixels", hdr.saturated},
                                    {"dark_pixels", hdr.dark}});
      save(step + 1 == total ? "complete" : "in-progress");
      ++result.frames_taken;
      if (options.progress) options.progress(step + 1, total);
    }
  } catch (const Error& e) {
    manifest["status"] = "interrupted";
    manifest["last_error"] = e.what();
    json_util::write_file(manifest_path, manifest);
    throw Error(std::string(e.what()) + " (" + std::to_string(manifest["frames"].size()) +
                " frames are complete; continue with --resume)");
  }
  result.frames_done = total;
  return result;
}

SessionFrame read_session_frame(const fs::path& path) {
  SessionFrame f;
  const ImageF image = read_exr_float(path, {"R", "G", "B", "valid"}, &f.attributes);
  if (f.attributes["biscale.format"] != kFrameFormat) throw Error(path.string() + ": not a biscale capture frame");
  f.radiance = ImageF(image.width, image.height, 3);
  f.valid = ImageF(image.width, image.height, 1);
  for (std::size_t k = 0; k < std::size_t(image.width) * image.height; ++k) {
    for (int c = 0; c < 3; ++c) f.radiance.data[3 * k + c] = image.data[4 * k + c];
    f.valid.data[k] = image.data[4 * k + 3];
  }
  return f;
}

void read_session_frames(const std::vector<fs::path>& files,
                         const std::function<void(std::size_t, const SessionFrame&)>& visit) {
  constexpr std::size_t kBatch = 4;  // frames held at once
  std::vector<SessionFrame> batch(kBatch);
  for (std::size_t first = 0; first < files.size(); first += kBatch) {
    const std::size_t n = std::min(kBatch, files.size() - first);
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t k) { batch[k] = read_session_frame(files[first + k]); });
    for (std::size_t k = 0; k < n; ++k) visit(first + k, batch[k]);
  }
}

}  // namespace biscale::capture
