#pragma once
// Whole-surface mapping (paper Sec. 4.3, Fig. 6): the per-pixel patches of
// the first two stages tiled into one continuous height field, the print's.
//
//  1. Tiling. Pixel (x, y)'s patch covers vertices (x N_h .. (x + 1) N_h,
//     y N_h .. (y + 1) N_h) of the surface's grid. Each patch is raised by an
//     offset so that neighbours meet: the offsets minimise the squared
//     mismatch over every shared edge (a Poisson problem on the pixel grid;
//     tilted patches, whose ramps integrate the normal map, then climb
//     together). Each shared vertex takes the mean of the patches that meet
//     there (the paper's initialisation); interior vertices keep their patch's.
//  2. Boundary weights. With the heights fixed, each pixel's effective BRDF,
//     its visibility cast against its real neighbours (not the periodic
//     tiling), is linear in its facet weights: its interior facets keep
//     theirs, its boundary facets (those touching the patch's edge) get the
//     bounded least-squares weights against its target, then every facet its
//     printable inks. Pixels are independent here, so the result is the same
//     on any thread count.
//
// Not yet built: the paper's sweeps over 2 x 2 blocks that also move the
// boundary heights.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <vector>

#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/ink_assignment.hpp"
#include "biscale/mapping/patches_file.hpp"
#include "biscale/mapping/svbrdf_mapping.hpp"

namespace biscale::mapping {

/// The whole print: its vertex grid, and every facet's weights and inks.
struct Surface {
  int width = 0, height = 0;  ///< pixels
  PatchGeometry geometry;     ///< of each pixel's patch
  /// (width N_h + 1) x (height N_h + 1) vertex heights in mm, row-major
  /// (index j * columns() + i, vertex (i, j) at (i p, j p)).
  std::vector<double> heights;
  int terms = 0, channels = 0;
  /// Pixel-major (row-major pixels), then the patch's facet (height_field.hpp's
  /// numbering), then the basis term / ink channel.
  std::vector<double> weights;
  std::vector<std::uint8_t> inks;

  int columns() const { return width * geometry.n_h + 1; }
  int rows() const { return height * geometry.n_h + 1; }
  double height_at(int i, int j) const { return heights[std::size_t(j) * std::size_t(columns()) + std::size_t(i)]; }
  /// Pixel (x, y)'s patch cut out of the surface (its own vertices).
  HeightField patch_field(int x, int y) const;
  /// The height given to vertices beyond the print: below all of its own, so
  /// that they block no ray (a ray that passes under the print's edge has
  /// already met the print).
  double beyond_print_mm() const;
  /// Pixel (x, y)'s real neighbours: the square window of (2 neighbours + 1)^2
  /// pixels around it, vertices beyond the print at `beyond_mm`
  /// (beyond_print_mm(), computed once by the caller).
  Surroundings surroundings(int x, int y, int neighbours, double beyond_mm) const;
};

/// Step 1 above, from a mapping of a width x height SVBRDF (map_svbrdf's or
/// map_shading_frames' result). Heights are rounded to float32, the surface
/// file's precision, so that the file holds exactly the surface mapped.
Surface tile_patches(const SvbrdfMappingResult& mapping, int width, int height, int channels);

/// What the print's limits say of a surface: the steepest facet and the
/// largest relief range of a patch (its heights above the plane that its
/// edges' mean slopes tilt).
struct SurfaceLimitsReport {
  double steepest_rad = 0.0, widest_relief_mm = 0.0;
  std::size_t steep_facets = 0, wide_patches = 0;  ///< beyond the limits
};
SurfaceLimitsReport check_limits(const Surface& surface, const ManufacturingLimits& limits);

struct WholeSurfaceOptions {
  int neighbours = 1;           ///< pixels on each side whose relief a pixel's rays are cast against
  int error_subdivisions = 16;  ///< visibility sample points per facet edge
  PrintableOptions printable;
  int block_pixels = 256;  ///< pixels per checkpointed block
  /// Where finished blocks are kept (empty: nowhere); blocks found there are
  /// loaded instead of redone.
  std::filesystem::path checkpoint_dir;

  /// Throws biscale::Error naming the option that is out of range.
  void validate() const;
};

/// Each pixel's errors on the surface, real neighbours' visibility.
struct SurfaceErrors {
  std::vector<double> before;   ///< the tiled surface's weights (step 1)
  std::vector<double> mapped;   ///< after step 2, the weights
  std::vector<double> printed;  ///< and the inks
};

/// Called with (done, total) pixels.
using SurfaceProgress = std::function<void(std::size_t done, std::size_t total)>;

/// Step 2 above, in place, against each pixel's rotated BRDF of `svbrdf`
/// sampled on `domain`; in parallel (TBB). Throws biscale::Error when the
/// surface is not of the SVBRDF's size or the gamut's basis and channels.
SurfaceErrors refit_boundaries(Surface& surface, const Svbrdf& svbrdf, const gamut::Gamut& gamut,
                               const AngularDomain& domain, const WholeSurfaceOptions& options,
                               const SurfaceProgress& progress = {});

/// The per-pixel view of a surface (docs/formats.md, "patches"): every
/// pixel's own patch cut out of it, its weights and inks, `errors.mapped`
/// and `errors.printed`; clusters and height rounds from `mapping`.
PatchesFile surface_patches(const Surface& surface, const SurfaceErrors& errors, const SvbrdfMappingResult& mapping,
                            const SvbrdfMappingOptions& options, std::vector<std::string> channels,
                            nlohmann::json provenance);

/// The surface files in `dir` (docs/formats.md, "surface"): heights.exr (the
/// vertex grid, float32 mm) beside `patches` (surface_patches'), and
/// surface.json describing both, with `summary` (errors, limits) in it.
void write_surface(const std::filesystem::path& dir, const Surface& surface, const PatchesFile& patches,
                   const nlohmann::json& summary);
/// Reads them back; throws biscale::Error naming the file and field when
/// they are damaged or disagree (sizes, a pixel's patch not the grid's).
Surface read_surface(const std::filesystem::path& dir);

}  // namespace biscale::mapping
