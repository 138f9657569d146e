// Speed of reconstructing a captured chart, printed as a table.
// Usage: bench_reconstruct SESSION_DIR CHART.json [max_pixels]
// The session is a virtual-lab capture (its rig carries the sensitivity);
// make one with `biscale capture --rig samples/rig/bench_rig_2mp.json ...`.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "biscale/capture/session.hpp"
#include "biscale/core/error.hpp"
#include "biscale/reconstruct/reconstruct.hpp"

using namespace biscale;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SESSION_DIR CHART.json [max_pixels]\n", argv[0]);
    return 2;
  }
  try {
    const std::filesystem::path session = argv[1];
    const capture::Session recorded = capture::read_session(session);
    reconstruct::ReconstructOptions o;
    o.fit.radiometric_scale = recorded.rig.virtual_lab.at("sensitivity").get<double>();
    o.fit.fixed_f0 = 0.661;
    if (argc > 3) o.fit.max_pixels = std::atoi(argv[3]);
    const charts::InkChart chart = charts::read_chart_manifest(argv[2]);
    const reconstruct::Measurements m = reconstruct::reconstruct_session(session, chart, argv[2], o);
    const auto& t = m.times;
    std::printf("reconstruct, %d x %d camera (%.1f MP), %zu frames, %zu tiles, %d pixels per tile, %u threads\n",
                m.camera_width, m.camera_height, m.camera_width * double(m.camera_height) / 1e6, recorded.frames.size(),
                m.tiles.size(), o.fit.max_pixels, std::thread::hardware_concurrency());
    std::printf("%-34s %10s\n", "stage", "seconds");
    std::printf("%-34s %10.1f\n", "registration (mean of all frames)", t.registration);
    std::printf("%-34s %10.1f\n", "read frames, gather traces", t.reading);
    std::printf("%-34s %10.1f\n", "fit tiles", t.fitting);
    std::printf("%-34s %10.1f\n", "total", t.registration + t.reading + t.fitting);
    std::printf("%-34s %10.1f\n", "tiles per second (fit)", double(m.tiles.size()) / t.fitting);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_reconstruct: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
