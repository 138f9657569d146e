#pragma once
// The per-pixel result of BRDF mapping an SVBRDF (docs/formats.md,
// "patches"): every distinct height field, and per pixel which one it uses,
// its cluster, facet weights, facet inks and errors (mapped and printed). One
// versioned, checksummed binary file: a JSON header, then little-endian
// arrays, then the CRC-32 of all that precedes it.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/svbrdf_mapping.hpp"

namespace biscale::mapping {

struct PatchesFile {
  int width = 0, height = 0;
  PatchGeometry geometry;
  ManufacturingLimits limits;
  ThetaPhiGrid error_grid;
  int error_subdivisions = 16;
  std::vector<std::string> channels;                     ///< the gamut's ink channels
  int terms = 0;                                         ///< basis terms per facet
  std::vector<HeightField> patches;                      ///< distinct height fields: the clusters', then pixels' own
  std::vector<std::uint32_t> patch_of, cluster;          ///< per pixel, row-major
  std::vector<std::uint8_t> height_rounds;               ///< per pixel: 1 when it tried height rounds of its own
  std::vector<double> mapped_error, printed_error;       ///< per pixel
  std::vector<float> weights;                            ///< per pixel, facet, term
  std::vector<std::uint8_t> inks;                        ///< per pixel, facet, channel
  nlohmann::json provenance = nlohmann::json::object();  ///< no dates: equal runs give equal files

  std::size_t pixel_count() const { return std::size_t(width) * std::size_t(height); }
  int facet_count() const { return 2 * geometry.n_h * geometry.n_h; }
};

/// The file's content for a finished mapping of a width x height SVBRDF.
PatchesFile patches_from(const SvbrdfMappingResult& result, int width, int height, const SvbrdfMappingOptions& options,
                         std::vector<std::string> channels, int terms, nlohmann::json provenance);

/// The mapping `patches` holds, as the next stage takes it (weights as
/// stored, in float): each cluster's heights are the file's first patches (one
/// per cluster label), its representative its first pixel, and it is
/// isotropic when all its pixels' BRDFs in `svbrdf` are. Throws biscale::Error
/// when the file is not of `svbrdf`'s size or its indices disagree.
SvbrdfMappingResult mapping_from(const PatchesFile& patches, const Svbrdf& svbrdf);

/// Writes atomically (a temporary name, then a rename).
void write_patches(const std::filesystem::path& path, const PatchesFile& patches);
/// Throws biscale::Error naming the file and the field for one that is not a
/// patches file, is damaged (checksum, sizes, values) or of a newer version.
PatchesFile read_patches(const std::filesystem::path& path);

}  // namespace biscale::mapping
