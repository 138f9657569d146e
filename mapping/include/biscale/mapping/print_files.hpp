#pragma once
// The files a lab sends to its printers for a mapped surface (paper Sec. 5):
// the height field as a solid block for the 3D printer (binary STL, mm), and
// the facets' inks as an ink image for the UV flatbed printer, registered to
// the block by the Vernier scales (charts/vernier.hpp).
//
// Layout on the base plane (mm, +x right, +y up, +z out of the print): the
// surface covers [0, W] x [0, H]. A flat margin of whole grid cells holds
// the scales: the x scale's strip below the surface (y < 0, marks from x = 0
// along +x), the y scale's strip left of it (x < 0, marks from the block's
// top edge down, the ink image's +y). The block's top is one vertex grid at
// the surface's pitch: the surface's heights, lifted so that its lowest
// vertex lies at `base_mm`, and the margin flat at `base_mm`; the geometry
// scale's bars are boxes standing on the margin. The ink image covers the
// block's footprint from its top-left corner, one pixel per 25.4 / dpi mm;
// each pixel takes the ink of the facet its centre projects onto, the
// colour scale's bars lie over the geometry's, and the rest gets no ink.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <span>
#include <vector>

#include "biscale/charts/ink_image.hpp"
#include "biscale/charts/vernier.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/whole_surface.hpp"

namespace biscale::mapping {

struct PrintOptions {
  double base_mm = 7.0;            ///< the solid block under the lowest vertex
  charts::VernierOptions vernier;  ///< the scales; its dpi is the UV printer's
  std::string light_ink = "W";     ///< the ink left off the colour scale's bars

  /// Throws biscale::Error naming the option that is out of range.
  void validate() const;
};

/// Where the block, the surface and the scales lie (mm on the base plane).
struct PrintLayout {
  double x_min = 0.0, x_max = 0.0, y_min = 0.0, y_max = 0.0;              ///< the block's footprint
  int cells_left = 0, cells_below = 0, cells_right = 0, cells_above = 0;  ///< margin around the surface
  double surface_w_mm = 0.0, surface_h_mm = 0.0;
  double z_lift = 0.0;                    ///< added to every surface height: its lowest vertex at base_mm
  int image_width = 0, image_height = 0;  ///< the ink image, pixels
  double pixel_mm = 0.0;
  /// The colour scales' strips in the ink image: top-left pixel of each.
  std::array<int, 2> x_strip_px{}, y_strip_px{};
};
PrintLayout print_layout(const Surface& surface, const PrintOptions& options);

/// Every triangle of the print's mesh, counter-clockwise seen from outside,
/// in the order the files hold them, with the ink on it: a surface facet's
/// combination, empty elsewhere (margin, walls, bottom, scale bars).
using PrintTriangle =
    std::function<void(const Vec3& a, const Vec3& b, const Vec3& c, std::span<const std::uint8_t> ink)>;
void for_each_print_triangle(const Surface& surface, const PrintOptions& options, const PrintTriangle& visit);

/// The predicted diffuse albedo (linear RGB, sum_m w_m kd_m of the gamut's
/// interpolated weights) of ink combinations, each computed once.
class InkColours {
 public:
  explicit InkColours(const gamut::Gamut& gamut) : gamut_(gamut) {}
  Rgb albedo(std::span<const std::uint8_t> ink);

 private:
  const gamut::Gamut& gamut_;
  std::map<gamut::InkValues, Rgb, gamut::InkOrder> known_;
};

struct StlSummary {
  std::uint64_t triangles = 0;
  double volume_mm3 = 0.0;  ///< by the divergence theorem over the written triangles
  std::array<double, 3> min{}, max{};
};

/// Writes the block and the geometry scale's bars as binary STL in mm,
/// atomically, triangle by triangle (bounded memory): the block one closed
/// shell (every edge shared by two triangles of opposite orientation,
/// outward normals), each bar one more.
StlSummary write_print_stl(const std::filesystem::path& path, const Surface& surface, const PrintOptions& options);

/// The same mesh as a 3MF model (lib3mf, millimetres) for full-colour
/// printers: one object, indexed vertices, each triangle coloured by its
/// ink's predicted albedo (sRGB), the rest by no ink's. Written atomically.
void write_print_3mf(const std::filesystem::path& path, const Surface& surface, const gamut::Gamut& gamut,
                     const PrintOptions& options);

/// The ink image (see above) in the gamut's channels.
charts::InkImage print_ink_image(const Surface& surface, const std::vector<std::string>& channels,
                                 const PrintOptions& options);

}  // namespace biscale::mapping
