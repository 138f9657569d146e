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
//  2. Sweeps over 2 x 2 blocks (the paper's Fig. 6b). A block's variables
//     are the heights of the boundaries its four patches share (the cross
//     between them, its four ends excluded) and its patches' boundary facet
//     weights (facets touching a patch's edge); every other height and the
//     interior facets' weights stay fixed. Per block: the boundary weights'
//     bounded least squares, then L-BFGS on the cross heights with the
//     visibility held (the height step of BRDF mapping, summed over the four
//     patches), each patch's visibility cast against its real neighbours; the
//     move is kept when the block's error with the visibility recomputed
//     drops and no limit is broken that was not broken before, else halved.
//     The optimizer works on a reduced set of the error grid's directions
//     (BRDF mapping's step directions, drawn once from the seed) and the fit's
//     visibility points; sweeps repeat until one lowers the surface's mean
//     error there by less than a threshold (the paper's 0.001). Blocks whose
//     reads and writes cannot overlap (block origins (2 + neighbours) apart
//     in x and y) run in parallel, one class after another, so the result is
//     the same on any thread count.
//  3. Boundary weights. With the heights fixed, each pixel's effective BRDF,
//     its visibility cast against its real neighbours on the whole error
//     grid, is linear in its facet weights: its interior facets keep theirs,
//     its boundary facets get the bounded least-squares weights against its
//     target, then every facet its printable inks. The errors reported are
//     these, on the whole error grid with the error's visibility points.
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
  /// How each cell is split (height_field.hpp): (width N_h) x (height N_h),
  /// row-major (index j * (columns() - 1) + i for cell (i, j)), each pixel's
  /// cells its patch's.
  std::vector<Diagonal> diagonals;
  int terms = 0, channels = 0;
  /// Pixel-major (row-major pixels), then the patch's facet (height_field.hpp's
  /// numbering), then the basis term / ink channel.
  std::vector<double> weights;
  std::vector<std::uint8_t> inks;

  /// Throws biscale::Error when an array's size is not the grid's.
  void validate() const;
  int columns() const { return width * geometry.n_h + 1; }
  int rows() const { return height * geometry.n_h + 1; }
  double height_at(int i, int j) const { return heights[vertex_index(i, j)]; }
  Diagonal diagonal_at(int i, int j) const {
    return diagonals[std::size_t(j) * std::size_t(columns() - 1) + std::size_t(i)];
  }
  /// Pixel (x, y)'s patch cut out of the surface (its own vertices).
  HeightField patch_field(int x, int y) const;
  /// The height given to vertices beyond the print: below all of its own, so
  /// that they block no ray (a ray that passes under the print's edge has
  /// already met the print).
  double beyond_print_mm() const;
  std::size_t vertex_index(int i, int j) const { return std::size_t(j) * std::size_t(columns()) + std::size_t(i); }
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
  int neighbours = 1;  ///< pixels on each side whose relief a pixel's rays are cast against
  /// What the whole surface shares with BRDF mapping: the error grid and its
  /// visibility points (the errors reported), the fit's visibility points,
  /// step directions and L-BFGS iterations (the sweeps), the limits and the seed.
  BrdfMappingOptions brdf;
  PrintableOptions printable;
  int max_sweeps = 8;              ///< sweeps over the 2 x 2 blocks at most (0: none)
  double sweep_threshold = 0.001;  ///< a sweep lowering the mean error by less is the last
  /// Pixels per checkpointed block of the per-pixel passes.
  int block_pixels = 256;
  /// Within a block and within a class of the sweeps' 2 x 2 blocks, the work
  /// finished so far is saved once this many seconds have passed since the
  /// last save, so that a kill loses about that much (the results do not
  /// depend on it).
  double checkpoint_seconds = 30.0;
  /// Where finished work is kept (empty: nowhere): per-pixel blocks, and the
  /// sweeps after each class of 2 x 2 blocks (and within it, as above). Work
  /// found there is loaded instead of redone.
  std::filesystem::path checkpoint_dir;

  /// Throws biscale::Error naming the option that is out of range.
  void validate() const;
};

/// Each pixel's errors on the surface, real neighbours' visibility, on the
/// whole error grid.
struct SurfaceErrors {
  std::vector<double> before;   ///< the tiled surface (step 1), its patches' weights
  std::vector<double> mapped;   ///< after the sweeps and the boundary weights (steps 2 and 3)
  std::vector<double> printed;  ///< and the inks
  /// The sweeps' mean error (their reduced directions, boundary weights
  /// refit) before the first sweep and after each one kept.
  std::vector<double> sweeps;
};

/// What a long step is doing, for progress reports.
enum class SurfacePhase {
  tiled,    ///< the tiled surface's errors
  sweep,    ///< a sweep over the 2 x 2 blocks (`sweep` from 1; done and total in blocks)
  measure,  ///< the mean error after a sweep (`sweep` from 1)
  refit,    ///< the boundary weights and inks
};
/// Called with the phase, the sweep, and (done, total) pixels or blocks.
using SurfaceProgress = std::function<void(SurfacePhase phase, int sweep, std::size_t done, std::size_t total)>;

/// Steps 2 and 3 above, in place, against each pixel's rotated BRDF of
/// `svbrdf` on `domain` (MappingDomains(options.brdf).error); in parallel
/// (TBB). Throws biscale::Error when the surface is not of the SVBRDF's size,
/// the gamut's basis and channels or the options' geometry, or the domain not
/// the options' error grid.
SurfaceErrors map_whole_surface(Surface& surface, const Svbrdf& svbrdf, const gamut::Gamut& gamut,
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
