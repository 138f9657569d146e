#pragma once
// The printing gamut (paper Fig. 10): which BRDFs a print reproduces within
// an error bound, in three ways:
//
//   inks     a flat patch of one ink combination (the inks alone),
//   heights  a height field of one ink combination (Fig. 10's "D": the
//            facets' orientations alone shape the lobe; the better of BRDF
//            mapping's with one BRDF on every facet and the flat patch),
//   biscale  a bi-scale patch: heights and an ink combination per facet
//            (the best of BRDF mapping's patch and the other two modes',
//            which are bi-scale patches too).
//
// Here over a grid of isotropic Cook-Torrance targets in the (specular
// roughness, specular albedo) plane, the plane of the gamut's own picture
// (gamut_plot.hpp); every error is the printed patch's, on the mapping's
// error grid with exact visibility.
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "biscale/core/image_io.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/brdf_mapping.hpp"
#include "biscale/mapping/ink_assignment.hpp"

namespace biscale::mapping {

enum class PrintMode { inks, heights, biscale };
inline constexpr std::array<PrintMode, 3> kPrintModes{PrintMode::inks, PrintMode::heights, PrintMode::biscale};
const char* to_string(PrintMode mode);

struct PrintingGamutOptions {
  /// The targets' grid, each axis increasing and evenly spaced: Cook-Torrance
  /// alpha, and specular albedo: the mean over channels of ks f0.
  std::vector<double> roughness, albedo;
  Rgb diffuse = Rgb::Constant(0.05);  ///< every target's kd
  /// Every target's specular colour, ks = albedo / f0 times this over its
  /// channel mean: grey by default; a print's own base coat colour (its
  /// silver's tint) puts the plane within reach of inks that can only absorb.
  Rgb specular_colour = Rgb::Ones();
  double f0 = 0.661;    ///< every target's f0
  double bound = 0.05;  ///< reproduced: printed error below it
  BrdfMappingOptions mapping;
  PrintableOptions printable;
  /// Throws biscale::Error naming the option that is out of range.
  void validate() const;
};

struct PrintingGamutTarget {
  double roughness = 0.0, albedo = 0.0;
  std::array<double, 3> error{};  ///< printed error in each mode, kPrintModes' order
};

struct PrintingGamut {
  std::vector<PrintingGamutTarget> targets;  ///< albedo-major: albedo index * roughness count + roughness index
  /// Per mode: the targets reproduced, and the area of the plane they cover
  /// (each target its grid cell, roughness x albedo units; an axis of one
  /// value counts as 1 wide).
  std::array<int, 3> reproduced{};
  std::array<double, 3> area{};
};

/// Maps every target in the three modes, in parallel (TBB); the same on any
/// thread count. `progress` is called with (done, total) targets.
PrintingGamut printing_gamut(const gamut::Gamut& gamut, const PrintingGamutOptions& options,
                             const std::function<void(std::size_t, std::size_t)>& progress = {});

/// The picture's display (sRGB) colour of each class: the paper's orange
/// where inks alone reproduce a target, dark blue for its "D" (heights
/// alone), light blue for bi-scale only, grey where no mode does.
inline constexpr std::array<std::array<std::uint8_t, 3>, 4> kPrintingGamutColours{
    {{255, 150, 40}, {30, 60, 160}, {140, 190, 255}, {225, 225, 225}}};

/// The plane as a picture like paper Fig. 10: each target a cell of `cell`
/// pixels, coloured by the first mode that reproduces it (inks alone, else
/// heights alone, else bi-scale only; grey: none) and labelled with its
/// bi-scale error in percent, under the axes' values, a legend and the
/// modes' counts and areas. Linear RGB, for write_png. Throws biscale::Error
/// when `gamut` does not hold the options' grid or `cell` is under 24.
ImageF plot_printing_gamut(const PrintingGamut& gamut, const PrintingGamutOptions& options, int cell = 56);

}  // namespace biscale::mapping
