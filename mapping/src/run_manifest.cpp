#include "biscale/mapping/run_manifest.hpp"

#include <algorithm>
#include <limits>

#include "biscale/core/check.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"

namespace biscale::mapping {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr const char* kFormat = "biscale-run";
constexpr long long kMaxCount = std::numeric_limits<long long>::max();

bool is_stage_name(const std::string& name) {
  return std::find(kRunStageNames.begin(), kRunStageNames.end(), name) != kRunStageNames.end();
}

std::size_t count(const json& obj, const std::string& key, const std::string& where) {
  return std::size_t(json_util::get_integer(obj, key, where, 0, kMaxCount));
}

double fraction(const json& obj, const std::string& key, const std::string& where) {
  return json_util::get_number(obj, key, where, 0.0, std::numeric_limits<double>::max());
}

ErrorDistribution read_distribution(const json& obj, const std::string& key, const std::string& where) {
  const json& e = json_util::require(obj, key, where);
  const std::string at = where + "." + key;
  return {fraction(e, "mean", at), fraction(e, "median", at), fraction(e, "p95", at), fraction(e, "max", at)};
}

RunStage read_stage(const json& s, const std::string& name, const std::string& where) {
  RunStage st;
  st.pixels = count(s, "pixels", where);
  st.error_mapped = read_distribution(s, "error_mapped", where);
  st.error_printed = read_distribution(s, "error_printed", where);
  const json& seconds = json_util::require(s, "seconds", where);
  st.seconds = fraction(seconds, "total", where + ".seconds");
  st.finished = json_util::get_string(s, "finished", where);
  if (name == "surface") {
    st.neighbours = int(json_util::get_integer(s, "neighbours", where, 0, 1 << 20));
    st.error_before = read_distribution(s, "error_before", where);
    const json& l = json_util::require(s, "limits", where);
    const std::string at = where + ".limits";
    st.limits = {fraction(l, "steepest_rad", at), fraction(l, "widest_relief_mm", at), count(l, "steep_facets", at),
                 count(l, "wide_patches", at)};
  } else {
    st.pixels_mapped = count(s, "pixels_mapped", where);
    st.clusters = count(s, "clusters", where);
    st.height_refits = count(s, "height_refits", where);
    st.own_heights = count(s, "own_heights", where);
    const std::string at = where + ".seconds";
    st.times = {fraction(seconds, "clustering", at), fraction(seconds, "representatives", at),
                fraction(seconds, "designs", at), fraction(seconds, "members", at)};
  }
  return st;
}

json stage_json(const RunStage& st, const std::string& name) {
  json s = {{"done", true},
            {"pixels", st.pixels},
            {"error_mapped", error_distribution_json(st.error_mapped)},
            {"error_printed", error_distribution_json(st.error_printed)},
            {"seconds", {{"total", st.seconds}}},
            {"finished", st.finished}};
  if (name == "surface") {
    s["neighbours"] = st.neighbours;
    s["error_before"] = error_distribution_json(st.error_before);
    s["limits"] = limits_json(st.limits);
  } else {
    s["pixels_mapped"] = st.pixels_mapped;
    s["clusters"] = st.clusters;
    s["height_refits"] = st.height_refits;
    s["own_heights"] = st.own_heights;
    s["seconds"].update({{"clustering", st.times.clustering},
                         {"representatives", st.times.representatives},
                         {"designs", st.times.designs},
                         {"members", st.times.members}});
  }
  return s;
}

}  // namespace

json error_distribution_json(const ErrorDistribution& e) {
  return {{"mean", e.mean}, {"median", e.median}, {"p95", e.p95}, {"max", e.max}};
}

json limits_json(const SurfaceLimitsReport& limits) {
  return {{"steepest_rad", limits.steepest_rad},
          {"steep_facets", limits.steep_facets},
          {"widest_relief_mm", limits.widest_relief_mm},
          {"wide_patches", limits.wide_patches}};
}

RunManifest read_run_manifest(const fs::path& run_dir) {
  const fs::path file = run_dir / "run.json";
  const std::string where = file.string();
  if (!fs::is_regular_file(file)) throw Error(run_dir.string() + ": not a biscale run folder (no run.json)");
  const json j = json_util::parse_file(file);
  json_util::require_format(j, kFormat, 1, where);
  RunManifest run;
  const json& inputs = json_util::require(j, "inputs", where);
  for (const auto& [name, input] : {std::pair{"svbrdf", &run.svbrdf}, {"gamut", &run.gamut}}) {
    const std::string at = where + ": inputs." + name;
    const json& i = json_util::require(inputs, name, where + ": inputs");
    input->path = json_util::get_string(i, "path", at);
    input->fingerprint = json_util::get_string(i, "fingerprint", at);
  }
  run.options = json_util::require(j, "options", where);
  if (!run.options.is_object()) throw Error(where + ": options: expected a JSON object");
  const json& stages = json_util::require(j, "stages", where);
  if (!stages.is_object()) throw Error(where + ": stages: expected a JSON object");
  for (const auto& [name, s] : stages.items()) {
    const std::string at = where + ": stages." + name;
    if (!is_stage_name(name)) throw Error(at + ": not a stage (expected brdf, frames or surface)");
    if (!s.is_object()) throw Error(at + ": expected a JSON object");
    const json& done = json_util::require(s, "done", at);
    if (!done.is_boolean()) throw Error(at + ": field 'done' must be true or false");
    if (done.get<bool>()) run.stages[name] = read_stage(s, name, at);  // an unfinished one is run again
  }
  run.created = json_util::get_string(j, "created", where);
  run.software = json_util::get_string(j, "software", where);
  return run;
}

void write_run_manifest(const fs::path& run_dir, const RunManifest& run) {
  json stages = json::object();
  for (const auto& [name, st] : run.stages) {
    BISCALE_CHECK(is_stage_name(name));
    stages[name] = stage_json(st, name);
  }
  const auto input_json = [](const RunInput& i) { return json{{"path", i.path}, {"fingerprint", i.fingerprint}}; };
  json_util::write_file(run_dir / "run.json",
                        {{"format", kFormat},
                         {"version", 1},
                         {"inputs", {{"svbrdf", input_json(run.svbrdf)}, {"gamut", input_json(run.gamut)}}},
                         {"options", run.options},
                         {"stages", stages},
                         {"created", run.created},
                         {"software", run.software}});
}

}  // namespace biscale::mapping
