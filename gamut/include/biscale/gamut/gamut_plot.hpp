#pragma once
// Pictures of a gamut, in the spirit of paper Fig. 10's isotropic gamut.
#include "biscale/core/image_io.hpp"
#include "biscale/gamut/gamut.hpp"

namespace biscale::gamut {

/// Every lookup-table entry (small dots) and measured combination (rings) at
/// its specular roughness (x: the specular-albedo-weighted mean of the basis'
/// alpha) and specular albedo (y: sum_m w_m mean(ks_m) f0_m, the smooth-surface
/// normal-incidence value), coloured by its diffuse albedo sum_m w_m kd_m.
/// Linear RGB, for write_png.
ImageF plot_isotropic_gamut(const Gamut& gamut, int width = 900, int height = 640);

/// The basis-size curve of a gamut whose N_m was chosen from the data: mean,
/// 95th percentile and maximum fit error against N_m, the rule's threshold
/// and the chosen size marked. Throws biscale::Error for a fixed N_m (no
/// curve).
ImageF plot_basis_sizes(const Gamut& gamut, int width = 640, int height = 420);

/// The basis BRDFs' slices (view at 30 degrees), side by side, each exposed
/// on its own.
ImageF plot_basis(const Gamut& gamut, int cell = 160);

}  // namespace biscale::gamut
