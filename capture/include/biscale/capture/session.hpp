#pragma once
// Capture sessions: for every light position, an exposure bracket merged to
// linear radiance and written as one OpenEXR frame, with a session.json
// manifest. A session interrupted in any way (Ctrl-C, kill, a device error)
// leaves only complete frames, and continues with `resume`.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>

#include "biscale/capture/devices.hpp"
#include "biscale/capture/hdr.hpp"
#include "biscale/capture/rig.hpp"
#include "biscale/core/progress.hpp"

namespace biscale::capture {

struct SessionOptions {
  std::filesystem::path out;
  bool resume = false;
  HdrOptions hdr;
  /// Recorded in session.json and compared on resume (chart, seed, ...).
  nlohmann::json context = nlohmann::json::object();
  /// Hidden truth of a virtual session, written to virtual_truth.json.
  nlohmann::json virtual_truth;
  ProgressCallback progress;
  /// Checked between frames; when set, the session stops after the current frame.
  const std::atomic<bool>* cancel = nullptr;
  /// Free bytes at a path; replaceable to simulate a full disk.
  std::function<std::uintmax_t(const std::filesystem::path&)> free_space;
  /// Throws biscale::Error naming the field: no output folder, HDR options
  /// that do not hold, a context that is not a JSON object.
  void validate() const;
};

enum class SessionStatus { complete, interrupted };

struct SessionResult {
  SessionStatus status = SessionStatus::complete;
  std::size_t frames_done = 0;   ///< complete frames in the session now
  std::size_t frames_taken = 0;  ///< frames taken by this call
};

/// Runs (or resumes) a session. Throws biscale::Error for an existing output
/// without `resume`, a resume of a session with another rig or context, too
/// little free disk space, and device failures (after which the session can
/// be resumed).
SessionResult run_session(const Rig& rig, const CameraResponse& response, Camera& camera, LightStage& stage,
                          const SessionOptions& options);

/// One frame as a session's manifest lists it.
struct SessionFrameEntry {
  std::filesystem::path file;  ///< the session folder joined with the frame's name there
  Vec3 light_position_mm = Vec3::Zero();
};

/// A capture session's manifest (session.json, docs/formats.md), read and
/// checked: format and version, the rig, the camera, the status and every
/// frame in order, each a file inside the session folder.
struct Session {
  std::filesystem::path dir;
  Rig rig;
  std::string camera_id;
  std::string status;  ///< complete, in-progress or interrupted
  nlohmann::json context = nlohmann::json::object();
  std::vector<SessionFrameEntry> frames;

  /// Every light position of the rig has its frame.
  bool complete() const { return status == "complete" && frames.size() == rig.positions.size(); }
};

/// Reads dir/session.json. Throws biscale::Error naming the file and the
/// field: no manifest, a newer version, a frame listed out of order, more
/// frames than the rig has positions, a frame name that leaves the folder.
Session read_session(const std::filesystem::path& dir);

/// A session frame: radiance (channels R, G, B; camera units per second) and
/// the per-pixel validity of the merge (channel "valid", 0 or 1).
struct SessionFrame {
  ImageF radiance;
  ImageF valid;
  ExrAttributes attributes;
};
SessionFrame read_session_frame(const std::filesystem::path& path);

/// Reads the frames a few at a time in parallel (decoding dominates) and
/// hands each to `visit` in file order, so what it accumulates is the same
/// whatever the thread count.
void read_session_frames(const std::vector<std::filesystem::path>& files,
                         const std::function<void(std::size_t index, const SessionFrame& frame)>& visit);

}  // namespace biscale::capture
