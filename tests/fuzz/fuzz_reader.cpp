// One libFuzzer harness for every file reader a user can be handed
// (docs/formats.md), the reader chosen when the harness starts by the
// environment variable BISCALE_FUZZ_READER (tests/fuzz/run_fuzzer.sh sets it):
// one build serves them all. The input becomes the file a reader opens or, for
// a folder format, replaces one file of a valid folder (BISCALE_FUZZ_FOLDER;
// the input's first byte picks which, in name order).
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

// A reader and what it is handed: a file with this extension (readers choose
// their parser by it), or a folder (an empty extension).
struct FormatReader {
  std::string extension;
  Reader read;
};

// A measured or tabulated BRDF file, read and evaluated.
template <typename FileBrdf>
Reader file_brdf_reader() {
  return [](const fs::path& p) {
    const FileBrdf b = FileBrdf::read(p);
    evaluate([&](const Vec3& i, const Vec3& o) { return b.eval(i, o); });
  };
}

const std::map<std::string, FormatReader>& readers() {
  static const std::map<std::string, FormatReader> table = {
      {"rgl", {".bsdf", file_brdf_reader<RglBrdf>()}},
      {"merl", {".binary", file_brdf_reader<MerlBrdf>()}},
      {"tabulated", {".exr", file_brdf_reader<TabulatedBrdf>()}},
      {"brdf_spec",
       {".json",
        [](const fs::path& p) {
          const Brdf b = load_brdf(p.string());
          evaluate([&](const Vec3& i, const Vec3& o) { return b.eval(i, o); });
        }}},
      {"exr", {".exr", [](const fs::path& p) { (void)capture::read_session_frame(p); }}},
      {"picture", {".png", [](const fs::path& p) { (void)read_picture(p); }}},
      {"ink_tiff", {".tif", [](const fs::path& p) { (void)charts::read_ink_tiff(p); }}},
      {"svbrdf",
       {"",
        [](const fs::path& p) {
          const Svbrdf s = read_svbrdf(p);
          if (s.pixel_count() > 0) evaluate([&](const Vec3& i, const Vec3& o) { return s.brdf_at(0, 0).eval(i, o); });
        }}},
      {"gamut", {".gamut", [](const fs::path& p) { (void)gamut::read_gamut(p); }}},
      {"measurements",
       {".json",
        [](const fs::path& p) {
          // The reader samples each tile's BRDF for the basis fit: a small
          // grid keeps the executions many and the parsing the same.
          gamut::GamutOptions options;
          options.basis.grid = {2, 4};
          (void)gamut::read_measurements(p, options);
        }}},
      {"chart", {".json", [](const fs::path& p) { (void)charts::read_chart_manifest(p); }}},
      {"rig", {".json", [](const fs::path& p) { (void)capture::read_rig(p); }}},
      {"session", {"", [](const fs::path& p) { (void)capture::read_session(p); }}},
      {"patches", {".bin", [](const fs::path& p) { (void)mapping::read_patches(p); }}},
      {"surface", {"", [](const fs::path& p) { (void)mapping::read_surface(p); }}},
  };
  return table;
}

struct Harness {
  std::string name;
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

[[noreturn]] void refuse(const std::string& why) {
  std::fprintf(stderr, "fuzz: %s\n", why.c_str());
  std::abort();
}

std::string environment(const char* name) {
  const char* value = std::getenv(name);
  return value == nullptr ? std::string() : std::string(value);
}

Harness make_harness() {
  Harness h;
  h.name = environment("BISCALE_FUZZ_READER");
  const auto it = readers().find(h.name);
  if (it == readers().end()) {
    std::string names;
    for (const auto& [name, reader] : readers()) names += " " + name;
    refuse("BISCALE_FUZZ_READER is '" + h.name + "'; expected one of" + names);
  }
  h.read = it->second.read;
  h.work = fs::temp_directory_path() / ("biscale-fuzz-" + h.name + "-" + std::to_string(::getpid()));
  fs::remove_all(h.work);
  fs::create_directories(h.work);
  const std::string folder = environment("BISCALE_FUZZ_FOLDER");
  const bool folder_format = it->second.extension.empty();
  if (folder_format == folder.empty())
    refuse(h.name + (folder_format ? " reads a folder: BISCALE_FUZZ_FOLDER must name a valid one"
                                   : " reads a file: BISCALE_FUZZ_FOLDER must not be set"));
  if (!folder_format) {
    h.target = h.work / ("input" + it->second.extension);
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
    std::fprintf(stderr, "fuzz: %s: not a biscale::Error: %s\n", h.name.c_str(), e.what());
    std::abort();
  }
  if (!h.folder.empty()) {
    const std::string& original = h.originals[replaced];
    spill(h.folder[replaced], reinterpret_cast<const std::uint8_t*>(original.data()), original.size());
  }
  return 0;
}
