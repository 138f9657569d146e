// One libFuzzer harness per file reader a user can be handed (docs/formats.md),
// chosen at build time by BISCALE_FUZZ_READER. The input becomes the file a
// reader opens or, for a folder format, replaces one file of a valid folder
// (BISCALE_FUZZ_FOLDER; the input's first byte picks which, in name order).
// A reader must return or throw biscale::Error. Any other outcome is a finding:
// another exception (it would reach the user as "internal error"), a crash, a
// sanitizer report, or an allocation or running time past the limits that
// tests/fuzz/run_fuzzer.sh gives libFuzzer.
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "biscale/capture/rig.hpp"
#include "biscale/capture/session.hpp"
#include "biscale/charts/ink_chart.hpp"
#include "biscale/charts/ink_image.hpp"
#include "biscale/core/brdf.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"
#include "biscale/core/measured_brdf.hpp"
#include "biscale/core/svbrdf.hpp"
#include "biscale/core/tabulated_brdf.hpp"
#include "biscale/gamut/gamut.hpp"
#include "biscale/mapping/patches_file.hpp"
#include "biscale/mapping/whole_surface.hpp"

namespace fs = std::filesystem;
using namespace biscale;

namespace {

// A few directions over the hemisphere, so that a BRDF that was read is also
// evaluated (a table that passed its size checks but not its content's).
void evaluate(const std::function<Rgb(const Vec3&, const Vec3&)>& eval) {
  const Vec3 directions[] = {Vec3(0, 0, 1), Vec3(0.6, 0, 0.8), Vec3(-0.3, 0.4, std::sqrt(0.75)),
                             Vec3(0.999, 0, 0.0447)};
  for (const Vec3& wi : directions)
    for (const Vec3& wo : directions) (void)eval(wi.normalized(), wo.normalized());
}

// The reader under test: given the path of the file (or folder) to read.
using Reader = std::function<void(const fs::path&)>;

// A measured or tabulated BRDF file, read and evaluated.
template <typename FileBrdf>
Reader file_brdf_reader() {
  return [](const fs::path& p) {
    const FileBrdf b = FileBrdf::read(p);
    evaluate([&](const Vec3& i, const Vec3& o) { return b.eval(i, o); });
  };
}

const std::map<std::string, Reader>& readers() {
  static const std::map<std::string, Reader> table = {
      {"rgl", file_brdf_reader<RglBrdf>()},
      {"merl", file_brdf_reader<MerlBrdf>()},
      {"tabulated", file_brdf_reader<TabulatedBrdf>()},
      {"brdf_spec",
       [](const fs::path& p) {
         const Brdf b = load_brdf(p.string());
         evaluate([&](const Vec3& i, const Vec3& o) { return b.eval(i, o); });
       }},
      {"exr", [](const fs::path& p) { (void)capture::read_session_frame(p); }},
      {"picture", [](const fs::path& p) { (void)read_picture(p); }},
      {"ink_tiff", [](const fs::path& p) { (void)charts::read_ink_tiff(p); }},
      {"svbrdf",
       [](const fs::path& p) {
         const Svbrdf s = read_svbrdf(p);
         if (s.pixel_count() > 0) evaluate([&](const Vec3& i, const Vec3& o) { return s.brdf_at(0, 0).eval(i, o); });
       }},
      {"gamut", [](const fs::path& p) { (void)gamut::read_gamut(p); }},
      {"measurements",
       [](const fs::path& p) {
         // The reader samples each tile's BRDF for the basis fit: a small
         // grid keeps the executions many and the parsing the same.
         gamut::GamutOptions options;
         options.basis.grid = {2, 4};
         (void)gamut::read_measurements(p, options);
       }},
      {"chart", [](const fs::path& p) { (void)charts::read_chart_manifest(p); }},
      {"rig", [](const fs::path& p) { (void)capture::read_rig(p); }},
      {"session", [](const fs::path& p) { (void)capture::read_session(p); }},
      {"patches", [](const fs::path& p) { (void)mapping::read_patches(p); }},
      {"surface", [](const fs::path& p) { (void)mapping::read_surface(p); }},
  };
  return table;
}

struct Harness {
  Reader read;
  fs::path work;                 // this process's own folder
  fs::path target;               // what the reader is given
  std::vector<fs::path> folder;  // a folder format's files, in name order
  std::vector<std::string> originals;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void spill(const fs::path& p, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
}

Harness make_harness() {
  Harness h;
  const auto it = readers().find(BISCALE_FUZZ_READER);
  if (it == readers().end()) {
    std::fprintf(stderr, "fuzz: no reader named %s\n", BISCALE_FUZZ_READER);
    std::abort();
  }
  h.read = it->second;
  h.work = fs::temp_directory_path() /
           ("biscale-fuzz-" + std::string(BISCALE_FUZZ_READER) + "-" + std::to_string(::getpid()));
  fs::remove_all(h.work);
  fs::create_directories(h.work);
  const std::string folder = BISCALE_FUZZ_FOLDER;
  if (folder.empty()) {
    // Readers choose their parser by the file's extension.
    h.target = h.work / ("input" + std::string(BISCALE_FUZZ_EXTENSION));
    return h;
  }
  h.target = h.work / "folder";
  fs::copy(folder, h.target, fs::copy_options::recursive);
  for (const auto& e : fs::directory_iterator(h.target))
    if (e.is_regular_file()) h.folder.push_back(e.path());
  std::sort(h.folder.begin(), h.folder.end());
  for (const fs::path& p : h.folder) h.originals.push_back(slurp(p));
  return h;
}

Harness& harness() {
  static Harness h = make_harness();
  return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Harness& h = harness();
  std::size_t replaced = 0;
  if (h.folder.empty()) {
    spill(h.target, data, size);
  } else {
    if (size == 0) return -1;  // no file chosen: not worth keeping in the corpus
    replaced = data[0] % h.folder.size();
    spill(h.folder[replaced], data + 1, size - 1);
  }
  try {
    h.read(h.target);
  } catch (const Error&) {
    // the promised answer to a damaged file
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: %s: not a biscale::Error: %s\n", BISCALE_FUZZ_READER, e.what());
    std::abort();
  }
  if (!h.folder.empty()) {
    const std::string& original = h.originals[replaced];
    spill(h.folder[replaced], reinterpret_cast<const std::uint8_t*>(original.data()), original.size());
  }
  return 0;
}
