#pragma once
// The printer's BRDF gamut: the ink basis, every measured combination's
// weights, the K = 5 interpolation and the lookup table, built from a chart's
// measurements and kept in one versioned, checksummed file (docs/formats.md,
// "gamut").
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "biscale/gamut/basis_fit.hpp"
#include "biscale/gamut/ink_interpolation.hpp"
#include "biscale/gamut/ink_lookup.hpp"

namespace biscale::gamut {

using InkValues = std::vector<std::uint8_t>;  ///< per channel, 0..255

/// Ink combinations in lexicographic order, for maps keyed by them. Out of
/// line: GCC 12 inlines std::less on byte vectors into a memcmp whose bound
/// it cannot prove, and warns (-Wstringop-overread) at every map.
struct InkOrder {
  bool operator()(const InkValues& a, const InkValues& b) const;
};

struct GamutOptions {
  BasisFitOptions basis;
  InterpolationOptions interpolation;
  int lut_levels = 16;  ///< printable samples per ink channel in the lookup table
  /// Throws biscale::Error naming the field that is out of range (its
  /// parts' own validate() included).
  void validate() const;
};

/// What a gamut is built from: measured combinations, their BRDFs sampled on
/// basis_fit_domain(options.basis), and (when known) their fitted models.
struct GamutInput {
  std::vector<std::string> channels;
  std::vector<InkValues> inks;
  std::vector<BrdfSamples> samples;
  std::vector<std::optional<CookTorrance>> brdfs;
  nlohmann::json provenance = nlohmann::json::object();
};

/// The combination tiles of a measurements file (docs/formats.md,
/// "measurements"), sampled for the basis fit. Flagged tiles and control
/// tiles are left out and counted in provenance.skipped_*; throws
/// biscale::Error naming the file and field when it is not one.
GamutInput read_measurements(const std::filesystem::path& path, const GamutOptions& options);

/// The content of a gamut file.
struct GamutData {
  std::vector<std::string> channels;
  GamutOptions options;  ///< basis.grid, interpolation, lut_levels: what rebuilds the rest
  std::vector<CookTorrance> basis;
  BasisFitSummary fit;
  std::vector<InkValues> measured_inks;
  Eigen::MatrixXd measured_weights;  ///< combinations x terms
  std::vector<double> measured_errors;
  std::vector<std::optional<CookTorrance>> measured_brdfs;
  nlohmann::json provenance = nlohmann::json::object();
};

/// A gamut ready for queries: the data plus what is derived from it
/// deterministically (the basis metric, the interpolation, the lookup table).
class Gamut {
 public:
  explicit Gamut(GamutData data);

  const GamutData& data() const { return data_; }
  const Eigen::MatrixXd& gram() const { return gram_; }
  const InkInterpolation& interpolation() const { return interpolation_; }
  const InkLookup& lookup() const { return lookup_; }
  const std::vector<InkValues>& lookup_inks() const { return lookup_inks_; }
  /// Each lookup entry's basis weights (entries x terms), every row valid
  /// weights (w >= 0, sum <= 1: the interpolation projects them there).
  const Eigen::MatrixXd& lookup_weights() const { return lookup_weights_; }

  /// Basis weights of any ink combination (values 0..255 per channel).
  InterpolatedWeights weights_of(const InkValues& ink) const;
  /// The BRDF sum_m w_m rho_m, sampled on `domain`.
  BrdfSamples mixture(const Eigen::VectorXd& weights, const AngularDomain& domain) const;

 private:
  GamutData data_;
  Eigen::MatrixXd gram_;
  InkInterpolation interpolation_;
  std::vector<InkValues> lookup_inks_;
  Eigen::MatrixXd lookup_weights_;
  InkLookup lookup_;
};

/// Fits the basis and builds the gamut (throws biscale::Error on bad input).
Gamut build_gamut(const GamutInput& input, const GamutOptions& options);

/// Writes atomically; refuses to replace an existing file unless `overwrite`.
void write_gamut(const std::filesystem::path& path, const Gamut& gamut, bool overwrite);
/// Throws biscale::Error naming the file for one that is not a gamut, is
/// corrupted (checksum), truncated, or of a newer format version.
Gamut read_gamut(const std::filesystem::path& path);

}  // namespace biscale::gamut
