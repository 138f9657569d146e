#include "biscale/gamut/gamut.hpp"

#include <tbb/parallel_for.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "biscale/core/provenance.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace biscale::gamut {
namespace {

constexpr const char* kFormat = "biscale-gamut";
// 2: interpolation.space (version 1 files interpolate in coverage).
// 3: basis_fit.size_rule, summary.size_curve and size_choice (N_m chosen
//    from the data; null and absent for a fixed N_m).
constexpr int kVersion = 3;

std::string crc32_hex(const std::string& text) {
  const uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(text.data()), uInt(text.size()));
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08lx", static_cast<unsigned long>(crc));
  return buf;
}

// Lexicographic order of ink vectors, element by element (GCC 12 warns
// falsely on the memcmp that std::less of byte vectors compiles to).
struct InkLess {
  bool operator()(const InkValues& a, const InkValues& b) const {
    return std::lexicographical_compare(a.begin(), a.end(), b.begin(), b.end(),
                                        [](std::uint8_t x, std::uint8_t y) { return x < y; });
  }
};

Eigen::VectorXd ink_coordinates(const InkValues& ink) {
  Eigen::VectorXd c(Eigen::Index(ink.size()));
  for (std::size_t k = 0; k < ink.size(); ++k) c[Eigen::Index(k)] = ink[k] / 255.0;
  return c;
}

Eigen::MatrixXd gram_of(const GamutData& d) {
  const AngularDomain domain = basis_fit_domain(d.options.basis);
  return basis_gram(tabulate_basis(d.basis, domain), domain);
}

InkInterpolation interpolation_of(const GamutData& d, const Eigen::MatrixXd& gram) {
  Eigen::MatrixXd inks(Eigen::Index(d.measured_inks.size()), Eigen::Index(d.channels.size()));
  for (std::size_t c = 0; c < d.measured_inks.size(); ++c)
    inks.row(Eigen::Index(c)) = ink_coordinates(d.measured_inks[c]);
  return InkInterpolation(std::move(inks), d.measured_weights, gram, d.options.interpolation);
}

// The printable samples: every channel at lut_levels evenly spaced values,
// plus the measured combinations; sorted, so the table is the same on every
// load.
std::vector<InkValues> lookup_entries(const GamutData& d) {
  std::set<InkValues, InkLess> entries(d.measured_inks.begin(), d.measured_inks.end());
  const int levels = d.options.lut_levels, channels = int(d.channels.size());
  std::size_t total = 1;
  for (int c = 0; c < channels; ++c) total *= std::size_t(levels);
  for (std::size_t k = 0; k < total; ++k) {
    InkValues ink(static_cast<std::size_t>(channels));
    std::size_t rest = k;
    for (int c = channels - 1; c >= 0; --c) {
      ink[std::size_t(c)] = std::uint8_t(std::lround(255.0 * double(rest % std::size_t(levels)) / (levels - 1)));
      rest /= std::size_t(levels);
    }
    entries.insert(std::move(ink));
  }
  return {entries.begin(), entries.end()};
}

Eigen::MatrixXd lookup_weights_of(const std::vector<InkValues>& entries, const InkInterpolation& interpolation,
                                  Eigen::Index terms) {
  Eigen::MatrixXd w(Eigen::Index(entries.size()), terms);
  tbb::parallel_for(std::size_t(0), entries.size(), [&](std::size_t k) {
    w.row(Eigen::Index(k)) = interpolation.interpolate(ink_coordinates(entries[k])).weights.transpose();
  });
  return w;
}

// Ink channel names: each a name of its own (they label the print's TIFF channels).
void check_channels(const std::vector<std::string>& channels, const std::string& where) {
  if (channels.empty()) throw Error(where + ": no ink channels");
  for (std::size_t c = 0; c < channels.size(); ++c) {
    if (channels[c].empty()) throw Error(where + ": ink channel " + std::to_string(c) + " has an empty name");
    for (std::size_t e = 0; e < c; ++e)
      if (channels[e] == channels[c])
        throw Error(where + ": ink channel '" + channels[c] + "' is named twice (channels " + std::to_string(e) +
                    " and " + std::to_string(c) + ")");
  }
}

void validate(const GamutData& d, const std::string& where) {
  check_channels(d.channels, where);
  if (d.basis.empty()) throw Error(where + ": no basis BRDFs");
  if (d.measured_inks.empty()) throw Error(where + ": no measured combinations");
  if (d.options.lut_levels < 2 || d.options.lut_levels > 256)
    throw Error(where + ": lookup levels must be 2 to 256, not " + std::to_string(d.options.lut_levels));
  double entries = std::pow(double(d.options.lut_levels), double(d.channels.size()));
  if (entries > 2e7)
    throw Error(where + ": " + std::to_string(d.options.lut_levels) + " levels per channel over " +
                std::to_string(d.channels.size()) +
                " channels make too large a lookup table (over 20 million entries)");
  if (d.measured_weights.rows() != Eigen::Index(d.measured_inks.size()) ||
      d.measured_weights.cols() != Eigen::Index(d.basis.size()))
    throw Error(where + ": measured weights are " + std::to_string(d.measured_weights.rows()) + " x " +
                std::to_string(d.measured_weights.cols()) + ", expected " + std::to_string(d.measured_inks.size()) +
                " x " + std::to_string(d.basis.size()));
  for (std::size_t c = 0; c < d.measured_inks.size(); ++c) {
    if (d.measured_inks[c].size() != d.channels.size())
      throw Error(where + ": measured combination " + std::to_string(c) + " has " +
                  std::to_string(d.measured_inks[c].size()) + " ink values, expected " +
                  std::to_string(d.channels.size()));
    const auto w = d.measured_weights.row(Eigen::Index(c));
    if (w.minCoeff() < 0.0 || w.sum() > 1.0 + 1e-9)
      throw Error(where + ": measured combination " + std::to_string(c) + " has weights outside w >= 0, sum <= 1");
  }
}

// Version 3's record of how N_m was chosen: the rule (null for a fixed N_m)
// and, with a rule, the fitted sizes and the choice, which must be among them.
void read_size_choice(const json& fit, const json& summary, const std::string& at, GamutData& d) {
  const json& rule = json_util::require(fit, "size_rule", at);
  if (rule.is_null()) return;
  if (!rule.is_object()) throw Error(at + ": field 'size_rule' must be null or an object");
  const std::string rw = at + ".size_rule";
  BasisSizeRule r;
  r.min_terms = int(json_util::get_integer(rule, "min_terms", rw, 1, 16));
  r.max_terms = int(json_util::get_integer(rule, "max_terms", rw, r.min_terms, 16));
  r.within = json_util::get_number(rule, "within", rw, 0, 1);
  r.enough = json_util::get_number(rule, "enough", rw, 0, 1);
  d.options.basis.size_rule = r;
  const std::string sw = at + ".summary";
  const json& curve = json_util::require(summary, "size_curve", sw);
  if (!curve.is_array() || curve.empty() || curve.size() > 16)
    throw Error(sw + ": field 'size_curve' must list the 1 to 16 fitted sizes");
  bool has_choice = false;
  for (std::size_t k = 0; k < curve.size(); ++k) {
    const std::string pw = sw + ".size_curve[" + std::to_string(k) + "]";
    BasisSizePoint p;
    p.terms = int(json_util::get_integer(curve[k], "terms", pw, 1, 16));
    if (k > 0 && p.terms != d.fit.size_curve.back().terms + 1)
      throw Error(pw + ": sizes must follow one another (" + std::to_string(d.fit.size_curve.back().terms) + " then " +
                  std::to_string(p.terms) + ")");
    p.mean_error = json_util::get_number(curve[k], "mean_error", pw, 0, 1e9);
    p.p95_error = json_util::get_number(curve[k], "p95_error", pw, 0, 1e9);
    p.max_error = json_util::get_number(curve[k], "max_error", pw, 0, 1e9);
    p.rms_error = json_util::get_number(curve[k], "rms_error", pw, 0, 1e9);
    p.refine_rounds = int(json_util::get_integer(curve[k], "refine_rounds", pw, 0, 1 << 20));
    has_choice = has_choice || p.terms == d.options.basis.terms;
    d.fit.size_curve.push_back(p);
  }
  if (!has_choice)
    throw Error(sw + ": the chosen size (basis_fit.terms " + std::to_string(d.options.basis.terms) +
                ") is not among the fitted sizes");
  d.fit.size_choice = json_util::get_string(summary, "size_choice", sw);
}

}  // namespace

Gamut::Gamut(GamutData data)
    : data_((validate(data, "gamut"), std::move(data))),
      gram_(gram_of(data_)),
      interpolation_(interpolation_of(data_, gram_)),
      lookup_inks_(lookup_entries(data_)),
      lookup_weights_(lookup_weights_of(lookup_inks_, interpolation_, Eigen::Index(data_.basis.size()))),
      lookup_(lookup_inks_, lookup_weights_, gram_) {}

bool InkOrder::operator()(const InkValues& a, const InkValues& b) const {
  for (std::size_t k = 0; k < std::min(a.size(), b.size()); ++k)
    if (a[k] != b[k]) return a[k] < b[k];
  return a.size() < b.size();
}

InterpolatedWeights Gamut::weights_of(const InkValues& ink) const {
  if (ink.size() != data_.channels.size())
    throw Error("gamut: " + std::to_string(ink.size()) + " ink values given, the gamut has " +
                std::to_string(data_.channels.size()) + " channels");
  return interpolation_.interpolate(ink_coordinates(ink));
}

BrdfSamples Gamut::mixture(const Eigen::VectorXd& weights, const AngularDomain& domain) const {
  BrdfSamples s = BrdfSamples::Zero(Eigen::Index(domain.pair_count()), 3);
  for (std::size_t m = 0; m < data_.basis.size(); ++m)
    if (weights[Eigen::Index(m)] != 0.0) s += weights[Eigen::Index(m)] * sample_brdf(Brdf(data_.basis[m]), domain);
  return s;
}

GamutInput read_measurements(const fs::path& path, const GamutOptions& options) {
  const fs::path file = fs::is_directory(path) ? path / "measurements.json" : path;
  const std::string where = file.string();
  if (!fs::exists(file))
    throw Error(where + ": file not found (expected a measurements.json from 'biscale reconstruct')");
  const json m = json_util::parse_file(file);
  json_util::require_format(m, "biscale-measurements", 1, where);
  GamutInput in;
  const json& inks = json_util::require(m, "inks", where);
  const json& channels = json_util::require(inks, "channels", where + ": inks");
  if (!channels.is_array()) throw Error(where + ": inks.channels: expected an array of names");
  for (const json& c : channels) {
    if (!c.is_string()) throw Error(where + ": inks.channels: expected names, found " + c.dump());
    in.channels.push_back(c.get<std::string>());
  }
  check_channels(in.channels, where + ": inks.channels");
  const AngularDomain domain = basis_fit_domain(options.basis);
  int flagged = 0, controls = 0;
  const json& tiles = json_util::require(m, "tiles", where);
  std::set<InkValues, InkLess> seen;
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    const json& t = tiles[k];
    const std::string at = where + ": tiles[" + std::to_string(k) + "]";
    if (json_util::get_string(t, "kind", at) != "combination") {
      ++controls;
      continue;
    }
    if (!json_util::require(t, "flags", at).empty()) {
      ++flagged;
      continue;
    }
    InkValues ink;
    for (const json& v : json_util::require(t, "values", at)) {
      if (!v.is_number_integer() || v.get<int>() < 0 || v.get<int>() > 255)
        throw Error(at + ": field 'values' must hold ink values 0..255");
      ink.push_back(std::uint8_t(v.get<int>()));
    }
    if (ink.size() != in.channels.size())
      throw Error(at + ": " + std::to_string(ink.size()) + " ink values for " + std::to_string(in.channels.size()) +
                  " channels");
    if (!seen.insert(ink).second) throw Error(at + ": the same ink combination appears twice");
    const Brdf brdf = brdf_from_json(json_util::require(t, "brdf", at), file.parent_path(), at + ": brdf");
    const auto* ct = std::get_if<CookTorrance>(&brdf.model());
    if (!ct) throw Error(at + ": field 'brdf' must be a cook-torrance model");
    in.inks.push_back(std::move(ink));
    in.brdfs.push_back(*ct);
  }
  in.samples.resize(in.inks.size());
  tbb::parallel_for(std::size_t(0), in.inks.size(),
                    [&](std::size_t k) { in.samples[k] = sample_brdf(Brdf(*in.brdfs[k]), domain); });
  in.provenance = {{"measurements", fs::absolute(file).lexically_normal().string()},
                   {"skipped_flagged", flagged},
                   {"skipped_controls", controls}};
  if (const auto p = m.find("provenance"); p != m.end() && p->is_object()) {
    if (p->contains("chart")) in.provenance["chart"] = (*p)["chart"];
    if (p->contains("session")) in.provenance["session"] = (*p)["session"];
  }
  return in;
}

void GamutOptions::validate() const {
  basis.validate();
  interpolation.validate();
  if (lut_levels < 2 || lut_levels > 256)
    throw Error("gamut options: lut_levels must be 2 to 256, not " + std::to_string(lut_levels));
}

Gamut build_gamut(const GamutInput& in, const GamutOptions& options) {
  options.validate();
  if (in.inks.size() != in.samples.size() || (!in.brdfs.empty() && in.brdfs.size() != in.inks.size()))
    throw Error("gamut: " + std::to_string(in.inks.size()) + " combinations, " + std::to_string(in.samples.size()) +
                " sampled BRDFs and " + std::to_string(in.brdfs.size()) + " models");
  if (int(in.inks.size()) < options.interpolation.neighbours)
    throw Error("gamut: " + std::to_string(in.inks.size()) +
                " usable measured combinations; the interpolation needs at least " +
                std::to_string(options.interpolation.neighbours));
  GamutData d;
  d.channels = in.channels;
  d.options = options;
  d.options.basis.progress = nullptr;
  const BasisFit fit = fit_brdf_basis(in.samples, options.basis);
  d.options.basis.terms = int(fit.basis.size());
  d.basis = fit.basis;
  d.fit = fit.summary;
  d.measured_inks = in.inks;
  d.measured_weights = fit.weights;
  d.measured_errors = fit.errors;
  d.measured_brdfs = in.brdfs.empty() ? std::vector<std::optional<CookTorrance>>(in.inks.size()) : in.brdfs;
  d.provenance = in.provenance;
  d.provenance["date"] = utc_timestamp();
  d.provenance["software"] = std::string("biscale ") + BISCALE_VERSION;
  return Gamut(std::move(d));
}

void write_gamut(const fs::path& path, const Gamut& gamut, bool overwrite) {
  if (fs::exists(path) && !overwrite) throw Error(path.string() + ": already exists; pass --overwrite to replace it");
  const GamutData& d = gamut.data();
  json basis = json::array(), measured = json::array();
  for (const CookTorrance& b : d.basis) basis.push_back(analytic_to_json(Brdf(b)));
  for (std::size_t c = 0; c < d.measured_inks.size(); ++c) {
    const Eigen::VectorXd w = d.measured_weights.row(Eigen::Index(c)).transpose();  // a contiguous copy
    measured.push_back({{"ink", d.measured_inks[c]},
                        {"weights", std::vector<double>(w.data(), w.data() + w.size())},
                        {"error", d.measured_errors[c]},
                        {"brdf", d.measured_brdfs[c] ? analytic_to_json(Brdf(*d.measured_brdfs[c])) : json(nullptr)}});
  }
  const BasisFitSummary& s = d.fit;
  json size_rule = nullptr, size_curve = json::array();
  if (const auto& r = d.options.basis.size_rule)
    size_rule = {
        {"min_terms", r->min_terms}, {"max_terms", r->max_terms}, {"within", r->within}, {"enough", r->enough}};
  for (const BasisSizePoint& p : s.size_curve)
    size_curve.push_back({{"terms", p.terms},
                          {"mean_error", p.mean_error},
                          {"p95_error", p.p95_error},
                          {"max_error", p.max_error},
                          {"rms_error", p.rms_error},
                          {"refine_rounds", p.refine_rounds}});
  const json content = {
      {"inks", {{"channels", d.channels}}},
      {"basis_fit",
       {{"terms", d.options.basis.terms},
        {"size_rule", size_rule},
        {"restarts", d.options.basis.restarts},
        {"seed", d.options.basis.seed},
        {"grid", {d.options.basis.grid.n_theta, d.options.basis.grid.n_phi}},
        {"domain", "isotropic reduction of the grid (exactly its relative errors for isotropic BRDFs)"},
        {"summary",
         {{"combinations", s.combinations},
          {"best_restart", s.best_restart},
          {"acls_error", std::isfinite(s.acls_error) ? json(s.acls_error) : json(nullptr)},  // null: no ACLS start
          {"refine_rounds", s.refine_rounds},
          {"termination", s.termination},
          {"mean_error", s.mean_error},
          {"p95_error", s.p95_error},
          {"max_error", s.max_error},
          {"size_curve", size_curve},
          {"size_choice", s.size_choice}}}}},
      {"basis", basis},
      {"measured", measured},
      {"interpolation",
       {{"neighbours", d.options.interpolation.neighbours},
        {"regularization", d.options.interpolation.regularization},
        {"space", to_string(d.options.interpolation.space)}}},
      {"lookup", {{"levels", d.options.lut_levels}, {"entries", gamut.lookup().size()}}},
      {"provenance", d.provenance}};
  const std::string text = content.dump();
  const json file = {
      {"format", kFormat}, {"version", kVersion}, {"checksum", "crc32:" + crc32_hex(text)}, {"content", content}};
  write_text_atomically(path, file.dump(1) + "\n");
}

Gamut read_gamut(const fs::path& path) {
  const std::string where = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(where + ": cannot open the gamut file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  json file;
  try {
    file = json::parse(buffer.str());
  } catch (const json::exception& e) {
    throw Error(where + ": truncated or damaged gamut file (not valid JSON: " + std::string(e.what()) + ")");
  }
  json_util::require_format(file, kFormat, kVersion, where);
  const json& content = json_util::require(file, "content", where);
  const std::string checksum = json_util::get_string(file, "checksum", where);
  if (checksum != "crc32:" + crc32_hex(content.dump()))
    throw Error(where +
                ": corrupted gamut file (its checksum does not match its content); rebuild it with "
                "'biscale gamut build'");
  GamutData d;
  const std::string at = where + ": content";
  for (const json& c : json_util::require(json_util::require(content, "inks", at), "channels", at + ".inks"))
    d.channels.push_back(c.get<std::string>());
  const json& fit = json_util::require(content, "basis_fit", at);
  d.options.basis.terms = int(json_util::get_integer(fit, "terms", at + ".basis_fit", 1, 16));
  d.options.basis.restarts = int(json_util::get_integer(fit, "restarts", at + ".basis_fit", 0, 1000));
  d.options.basis.seed = std::uint64_t(json_util::get_integer(fit, "seed", at + ".basis_fit", 0, 1LL << 62));
  const json& grid = json_util::require(fit, "grid", at + ".basis_fit");
  if (!grid.is_array() || grid.size() != 2) throw Error(at + ".basis_fit: field 'grid' must be [n_theta, n_phi]");
  d.options.basis.grid = {grid[0].get<int>(), grid[1].get<int>()};
  d.options.basis.grid.validate((at + ".basis_fit.grid").c_str());
  const json& sj = json_util::require(fit, "summary", at + ".basis_fit");
  const std::string sw = at + ".basis_fit.summary";
  d.fit.combinations = int(json_util::get_integer(sj, "combinations", sw, 0, 1 << 30));
  d.fit.best_restart = int(json_util::get_integer(sj, "best_restart", sw, 0, 1000));
  // Without ACLS starts there is no bound to record.
  d.fit.acls_error = d.options.basis.restarts == 0 && sj.contains("acls_error") && sj["acls_error"].is_null()
                         ? std::numeric_limits<double>::infinity()
                         : json_util::get_number(sj, "acls_error", sw, 0, 1e9);
  d.fit.refine_rounds = int(json_util::get_integer(sj, "refine_rounds", sw, 0, 1 << 20));
  d.fit.termination = json_util::get_string(sj, "termination", sw);
  d.fit.mean_error = json_util::get_number(sj, "mean_error", sw, 0, 1e9);
  d.fit.p95_error = json_util::get_number(sj, "p95_error", sw, 0, 1e9);
  d.fit.max_error = json_util::get_number(sj, "max_error", sw, 0, 1e9);
  if (file["version"].get<int>() >= 3) read_size_choice(fit, sj, at + ".basis_fit", d);
  const auto cook_torrance = [&](const json& spec, const std::string& w) {
    const Brdf b = brdf_from_json(spec, path.parent_path(), w);
    const auto* ct = std::get_if<CookTorrance>(&b.model());
    if (!ct) throw Error(w + ": expected a cook-torrance model");
    return *ct;
  };
  const json& basis = json_util::require(content, "basis", at);
  for (std::size_t m = 0; m < basis.size(); ++m)
    d.basis.push_back(cook_torrance(basis[m], at + ".basis[" + std::to_string(m) + "]"));
  if (int(d.basis.size()) != d.options.basis.terms)
    throw Error(at + ": " + std::to_string(d.basis.size()) + " basis BRDFs, basis_fit.terms says " +
                std::to_string(d.options.basis.terms));
  const json& measured = json_util::require(content, "measured", at);
  d.measured_weights.resize(Eigen::Index(measured.size()), Eigen::Index(d.basis.size()));
  for (std::size_t c = 0; c < measured.size(); ++c) {
    const std::string mw = at + ".measured[" + std::to_string(c) + "]";
    const json& e = measured[c];
    d.measured_inks.push_back(json_util::require(e, "ink", mw).get<InkValues>());
    const auto w = json_util::require(e, "weights", mw).get<std::vector<double>>();
    if (w.size() != d.basis.size())
      throw Error(mw + ": " + std::to_string(w.size()) + " weights, expected " + std::to_string(d.basis.size()));
    for (std::size_t m = 0; m < w.size(); ++m) d.measured_weights(Eigen::Index(c), Eigen::Index(m)) = w[m];
    d.measured_errors.push_back(json_util::get_number(e, "error", mw, 0, 1e9));
    const json& b = json_util::require(e, "brdf", mw);
    d.measured_brdfs.push_back(b.is_null() ? std::nullopt : std::optional(cook_torrance(b, mw + ".brdf")));
  }
  const json& interp = json_util::require(content, "interpolation", at);
  d.options.interpolation.neighbours = int(json_util::get_integer(interp, "neighbours", at + ".interpolation", 1, 64));
  d.options.interpolation.regularization =
      json_util::get_number(interp, "regularization", at + ".interpolation", 1e-12, 1.0);
  d.options.interpolation.space =
      file["version"].get<int>() >= 2
          ? ink_space_from_string(json_util::get_string(interp, "space", at + ".interpolation"), at + ".interpolation")
          : InkSpace::coverage;
  d.options.lut_levels =
      int(json_util::get_integer(json_util::require(content, "lookup", at), "levels", at + ".lookup", 2, 256));
  d.provenance = content.value("provenance", json::object());
  validate(d, where);
  return Gamut(std::move(d));
}

}  // namespace biscale::gamut
