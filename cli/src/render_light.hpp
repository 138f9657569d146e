#pragma once
// What 'biscale render' and 'biscale report' share: lights from the command
// line, and the files of one light's renders.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "biscale/core/svbrdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/render.hpp"
#include "cli_util.hpp"

namespace biscale::cli {

struct LightSpec {
  std::string text;  ///< as given
  mapping::Lighting lighting;
};

/// "point:THETA,PHI" (radians unless `degrees`) or "env:FILE.exr" (integrated
/// over `env_grid`); a usage error otherwise.
LightSpec parse_light(const std::string& text, bool degrees, const ThetaPhiGrid& env_grid);

/// The light when none is given: a point light 30 degrees from +Z towards +X.
LightSpec default_light();

/// What to render for one light: the input, the surface, or both.
struct RenderJob {
  const Svbrdf* input = nullptr;
  const mapping::Surface* surface = nullptr;
  const gamut::Gamut* gamut = nullptr;  ///< with `surface`
  mapping::RenderOptions options;
  double exposure = 0.0;  ///< the PNGs' scale; 0: the 99th percentile of the input's render (or the surface's) is white
  bool side_by_side = false;
};

/// Renders `light` and writes NAME-input, NAME-predicted and NAME-difference
/// (.exr, and .png enlarged by whole pixels), NAME-side_by_side.png when
/// asked, into `dir` (docs/formats.md, "render folder"); returns its entry of
/// render.json.
nlohmann::json render_light(const std::filesystem::path& dir, const std::string& name, const LightSpec& light,
                            const RenderJob& job, const GlobalOptions& g);

/// The PNGs' enlargement of a width x height render: each pixel a square of
/// this many pixels a side, so that small inputs can be seen.
int render_png_scale(int width, int height);

}  // namespace biscale::cli
