#include "biscale/mapping/patches_file.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/json_util.hpp"
#include "byte_io.hpp"

namespace biscale::mapping {
namespace {

constexpr char kMagic[] = "biscale-patches\n";  // 16 bytes
constexpr std::size_t kMagicSize = sizeof kMagic - 1;
// Version 2 added each patch's cell diagonals; a version 1 file's cells are
// all split along the rising diagonal.
constexpr int kVersion = 2;
// A header is a few kilobytes; anything larger is not one of ours.
constexpr std::uint64_t kMaxHeader = 1 << 20;
constexpr int kMaxSide = 16384;  // the SVBRDF format's limit

std::uint32_t crc_of(const std::string& bytes, std::size_t length) {
  return std::uint32_t(crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(bytes.data()), uInt(length)));
}

}  // namespace

PatchesFile patches_from(const SvbrdfMappingResult& result, int width, int height, const SvbrdfMappingOptions& options,
                         std::vector<std::string> channels, int terms, nlohmann::json provenance) {
  PatchesFile f;
  f.width = width;
  f.height = height;
  f.geometry = options.brdf.geometry;
  f.limits = options.brdf.limits;
  f.error_grid = options.brdf.error_grid;
  f.error_subdivisions = options.brdf.error_subdivisions;
  f.channels = std::move(channels);
  f.terms = terms;
  f.provenance = std::move(provenance);
  f.patches = result.cluster_heights;
  if (result.pixels.size() != f.pixel_count()) throw Error("patches file: the result does not cover the SVBRDF");
  for (const PixelMapping& p : result.pixels) {
    if (p.own_heights.empty()) {
      f.patch_of.push_back(p.cluster);
    } else {
      f.patch_of.push_back(std::uint32_t(f.patches.size()));
      f.patches.push_back(result.cluster_heights.at(p.cluster).with_heights(p.own_heights));
    }
    f.cluster.push_back(p.cluster);
    f.height_rounds.push_back(p.height_rounds ? 1 : 0);
    f.mapped_error.push_back(p.mapped_error);
    f.printed_error.push_back(p.printed_error);
    for (double w : p.weights) f.weights.push_back(float(w));
    f.inks.insert(f.inks.end(), p.inks.begin(), p.inks.end());
  }
  return f;
}

SvbrdfMappingResult mapping_from(const PatchesFile& f, const Svbrdf& svbrdf) {
  const std::size_t n = f.pixel_count();
  if (f.width != svbrdf.width || f.height != svbrdf.height)
    throw Error("patches file: it holds " + std::to_string(f.width) + " x " + std::to_string(f.height) +
                " pixels, the SVBRDF " + std::to_string(svbrdf.width) + " x " + std::to_string(svbrdf.height));
  std::uint32_t clusters = 0;
  for (std::uint32_t c : f.cluster) clusters = std::max(clusters, c + 1);
  if (clusters > f.patches.size()) throw Error("patches file: more clusters than patches");
  SvbrdfMappingResult r;
  r.cluster_heights.assign(f.patches.begin(), f.patches.begin() + clusters);
  r.clusters.label = f.cluster;
  r.clusters.representative.assign(clusters, std::uint32_t(-1));
  r.clusters.isotropic.assign(clusters, true);
  r.pixels.resize(n);
  const std::size_t weights = std::size_t(f.facet_count()) * std::size_t(f.terms);
  const std::size_t inks = std::size_t(f.facet_count()) * f.channels.size();
  for (std::size_t p = 0; p < n; ++p) {
    const std::uint32_t c = f.cluster[p];
    if (f.patch_of[p] != c && f.patch_of[p] < clusters)
      throw Error("patches file: pixel " + std::to_string(p) + " uses another cluster's heights");
    if (r.clusters.representative[c] == std::uint32_t(-1)) r.clusters.representative[c] = std::uint32_t(p);
    if (!svbrdf.brdf_at(int(p % std::size_t(f.width)), int(p / std::size_t(f.width))).isotropic())
      r.clusters.isotropic[c] = false;
    PixelMapping& m = r.pixels[p];
    m.cluster = c;
    m.height_rounds = f.height_rounds[p] != 0;
    if (f.patch_of[p] != c) {
      if (f.patches[f.patch_of[p]].diagonals() != f.patches[c].diagonals())
        throw Error("patches file: pixel " + std::to_string(p) + "'s own heights split their cells otherwise than cluster " +
                    std::to_string(c) + "'s");
      m.own_heights = f.patches[f.patch_of[p]].heights();
    }
    m.weights = Eigen::Map<const Eigen::VectorXf>(f.weights.data() + p * weights, Eigen::Index(weights)).cast<double>();
    m.inks.assign(f.inks.begin() + std::ptrdiff_t(p * inks), f.inks.begin() + std::ptrdiff_t((p + 1) * inks));
    m.mapped_error = f.mapped_error[p];
    m.printed_error = f.printed_error[p];
    r.height_refits += m.height_rounds ? 1 : 0;
    r.own_heights += m.own_heights.empty() ? 0 : 1;
  }
  for (std::uint32_t c = 0; c < clusters; ++c)
    if (r.clusters.representative[c] == std::uint32_t(-1))
      throw Error("patches file: cluster " + std::to_string(c) + " has no pixel");
  r.pixels_mapped = n;
  return r;
}

void write_patches(const std::filesystem::path& path, const PatchesFile& f) {
  const nlohmann::json header = {
      {"format", "biscale-patches"},
      {"version", kVersion},
      {"width", f.width},
      {"height", f.height},
      {"n_h", f.geometry.n_h},
      {"pitch_mm", f.geometry.pitch_mm},
      {"diagonals", "per patch after its heights, a byte per cell: 0 (i,j)-(i+1,j+1), 1 (i+1,j)-(i,j+1)"},
      {"limits", {{"max_height_range_mm", f.limits.max_height_range_mm}, {"max_slope_rad", f.limits.max_slope_rad}}},
      {"error_grid", {f.error_grid.n_theta, f.error_grid.n_phi}},
      {"error_subdivisions", f.error_subdivisions},
      {"channels", f.channels},
      {"terms", f.terms},
      {"patches", f.patches.size()},
      {"provenance", f.provenance}};
  detail::ByteWriter w;
  w.put_bytes(kMagic);
  const std::string text = header.dump();
  w.put<std::uint64_t>(text.size());
  w.put_bytes(text);
  for (const HeightField& h : f.patches) {
    w.put_span(std::span<const double>(h.heights()));
    w.put_span(std::span<const Diagonal>(h.diagonals()));
  }
  w.put_span(std::span<const std::uint32_t>(f.patch_of));
  w.put_span(std::span<const std::uint32_t>(f.cluster));
  w.put_span(std::span<const std::uint8_t>(f.height_rounds));
  w.put_span(std::span<const double>(f.mapped_error));
  w.put_span(std::span<const double>(f.printed_error));
  w.put_span(std::span<const float>(f.weights));
  w.put_span(std::span<const std::uint8_t>(f.inks));
  w.put<std::uint32_t>(crc_of(w.bytes(), w.bytes().size()));
  write_text_atomically(path, w.bytes());
}

PatchesFile read_patches(const std::filesystem::path& path) {
  const std::string where = path.string();
  detail::ByteReader r(read_text_file(path), where);
  if (r.remaining() < kMagicSize + 12 || r.get_bytes(kMagicSize) != kMagic)
    throw Error(where + ": not a biscale patches file (it does not start with 'biscale-patches')");
  const std::uint64_t header_size = r.get<std::uint64_t>();
  if (header_size > kMaxHeader || header_size > r.remaining()) r.fail("header length " + std::to_string(header_size));
  const nlohmann::json h = json_util::parse_text(r.get_bytes(std::size_t(header_size)), where);
  json_util::require_format(h, "biscale-patches", kVersion, where);
  const bool has_diagonals = h["version"].get<long long>() >= 2;
  const std::string& all = r.bytes();
  std::uint32_t stored;
  std::memcpy(&stored, all.data() + all.size() - sizeof stored, sizeof stored);
  if (crc_of(all, all.size() - sizeof stored) != stored)
    throw Error(where + ": damaged patches file (its CRC-32 does not match its content); map the SVBRDF again");
  PatchesFile f;
  using json_util::get_integer;
  using json_util::get_number;
  f.width = int(get_integer(h, "width", where, 1, kMaxSide));
  f.height = int(get_integer(h, "height", where, 1, kMaxSide));
  f.geometry.n_h = int(get_integer(h, "n_h", where, 2, 64));
  f.geometry.pitch_mm = get_number(h, "pitch_mm", where, 1e-6, 1e3);
  const nlohmann::json& limits = json_util::require(h, "limits", where);
  f.limits.max_height_range_mm = get_number(limits, "max_height_range_mm", where + ": limits", 0.0, 1e3);
  f.limits.max_slope_rad = get_number(limits, "max_slope_rad", where + ": limits", 0.0, 0.5 * kPi);
  const nlohmann::json& grid = json_util::require(h, "error_grid", where);
  if (!grid.is_array() || grid.size() != 2 || !grid[0].is_number_integer() || !grid[1].is_number_integer())
    throw Error(where + ": error_grid: expected [n_theta, n_phi]");
  f.error_grid = {grid[0].get<int>(), grid[1].get<int>()};
  f.error_grid.validate((where + ": error_grid").c_str());
  f.error_subdivisions = int(get_integer(h, "error_subdivisions", where, 1, 64));
  const nlohmann::json& channels = json_util::require(h, "channels", where);
  if (!channels.is_array() || channels.empty() || channels.size() > 16)
    throw Error(where + ": channels: expected an array of 1 to 16 ink channel names");
  for (const auto& c : channels) {
    if (!c.is_string()) throw Error(where + ": channels: expected names (strings)");
    f.channels.push_back(c.get<std::string>());
  }
  f.terms = int(get_integer(h, "terms", where, 1, 256));
  if (h.contains("provenance")) f.provenance = h["provenance"];
  const std::uint64_t patches = std::uint64_t(get_integer(h, "patches", where, 1, 2LL * kMaxSide * kMaxSide));
  const std::size_t pixels = f.pixel_count(), facets = std::size_t(f.facet_count());
  const std::size_t heights = std::size_t((f.geometry.n_h + 1) * (f.geometry.n_h + 1));
  const std::size_t cells = has_diagonals ? std::size_t(f.geometry.n_h * f.geometry.n_h) : 0;
  // Every section's size from the header, checked against the bytes there.
  const std::size_t per_pixel = 2 * sizeof(std::uint32_t) + 1 + 2 * sizeof(double) +
                                facets * std::size_t(f.terms) * sizeof(float) + facets * f.channels.size();
  if (patches > pixels + pixels ||
      r.remaining() != patches * (heights * sizeof(double) + cells) + pixels * per_pixel + 4)
    r.fail("sections' sizes (" + std::to_string(patches) + " patches, " + std::to_string(pixels) + " pixels)");
  for (std::uint64_t p = 0; p < patches; ++p) {
    std::vector<double> v(heights);
    r.get_into(std::span<double>(v));
    if (has_diagonals)
      f.patches.emplace_back(f.geometry, std::move(v), r.get_diagonals(cells));
    else
      f.patches.emplace_back(f.geometry, std::move(v), Diagonal::rising);
  }
  const auto read = [&](auto& v, std::size_t count) {
    v.resize(count);
    r.get_into(std::span(v));
  };
  read(f.patch_of, pixels);
  read(f.cluster, pixels);
  read(f.height_rounds, pixels);
  read(f.mapped_error, pixels);
  read(f.printed_error, pixels);
  read(f.weights, pixels * facets * std::size_t(f.terms));
  read(f.inks, pixels * facets * f.channels.size());
  for (std::size_t p = 0; p < pixels; ++p)
    if (f.patch_of[p] >= patches || !std::isfinite(f.mapped_error[p]) || !std::isfinite(f.printed_error[p]))
      throw Error(where + ": pixel " + std::to_string(p % std::size_t(f.width)) + "," +
                  std::to_string(p / std::size_t(f.width)) + ": patch index or errors out of range");
  return f;
}

}  // namespace biscale::mapping
