// Speed of the virtual lab and of capture-session steps, printed as a table.
// Usage: bench_virtual_lab RIG.json CHART.json [frames]
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "bench_util.hpp"
#include "biscale/capture/hdr.hpp"
#include "biscale/capture/virtual_lab.hpp"
#include "biscale/charts/ink_chart.hpp"
#include "biscale/core/image_io.hpp"

using namespace biscale;
using namespace biscale::capture;

using bench::seconds_since;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s RIG.json CHART.json [frames]\n", argv[0]);
    return 2;
  }
  const int frames = argc > 3 ? std::atoi(argv[3]) : 4;
  const Rig rig = read_rig(argv[1]);
  const charts::InkChart chart = charts::read_chart_manifest(argv[2]);
  auto t0 = std::chrono::steady_clock::now();
  const VirtualRig v = make_virtual_rig(rig, chart, 1, argv[1]);
  const VirtualLab& lab = *v.lab;
  const double setup = seconds_since(t0);
  double render = 0, expose = 0, merge = 0, write = 0;
  const auto tmp = std::filesystem::temp_directory_path() / "biscale_bench_frame.exr";
  for (int f = 0; f < frames; ++f) {
    const Vec3 pos = rig.positions[std::size_t(f) * rig.positions.size() / frames];
    t0 = std::chrono::steady_clock::now();
    const ImageF radiance = lab.render_radiance(pos);
    render += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    std::vector<RawFrame> bracket;
    for (std::size_t e = 0; e < rig.exposures_s.size(); ++e)
      bracket.push_back(lab.expose(radiance, rig.exposures_s[e], std::uint64_t(f) * 64 + e));
    expose += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const HdrImage hdr = merge_hdr(bracket, v.response);
    merge += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    write_exr(tmp, hdr.radiance, {"R", "G", "B"}, {}, ExrCompression::none);
    write += seconds_since(t0);
  }
  std::filesystem::remove(tmp);
  const double per = (render + expose + merge + write) / frames;
  std::printf("virtual lab, %d x %d camera, %zu exposures per position, %d frames timed\n", rig.camera.width,
              rig.camera.height, rig.exposures_s.size(), frames);
  std::printf("%-28s %12s\n", "step", "seconds");
  std::printf("%-28s %12.3f\n", "setup (once)", setup);
  std::printf("%-28s %12.3f\n", "render radiance / frame", render / frames);
  std::printf("%-28s %12.3f\n", "expose bracket / frame", expose / frames);
  std::printf("%-28s %12.3f\n", "HDR merge / frame", merge / frames);
  std::printf("%-28s %12.3f\n", "write EXR / frame", write / frames);
  std::printf("%-28s %12.3f\n", "total / frame", per);
  std::printf("%-28s %12.1f\n", "session estimate (s)", setup + per * double(rig.positions.size()));
  return 0;
}
