#include <Model/COM/NMR_DLLInterfaces.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include "../common/mapping_fixtures.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/mapping/print_files.hpp"

namespace biscale::mapping {
namespace {

using namespace test;
namespace fs = std::filesystem;

// A 3 x 2 surface of random relief, its cells split along random
// diagonals, its inks distinct per facet.
Surface test_surface() {
  Surface s;
  s.width = 3;
  s.height = 2;
  s.geometry = {5, 0.14};
  s.terms = 6;
  s.channels = 4;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 0.2);
  for (int v = 0; v < s.columns() * s.rows(); ++v) s.heights.push_back(double(float(u(rng))));
  for (int c = 0; c < (s.columns() - 1) * (s.rows() - 1); ++c)
    s.diagonals.push_back(u(rng) < 0.1 ? Diagonal::rising : Diagonal::falling);
  const int facets = 2 * 25 * 6;
  s.weights.assign(std::size_t(facets * 6), 0.1);
  for (int f = 0; f < facets; ++f)
    for (int c = 0; c < 4; ++c) s.inks.push_back(std::uint8_t((f * 7 + c * 31) % 256));
  return s;
}

struct Stl {
  std::vector<std::array<std::array<float, 3>, 3>> triangles;
  std::vector<std::array<float, 3>> normals;
};

Stl read_stl(const fs::path& path) {
  const std::string bytes = read_text_file(path);
  Stl stl;
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, 4);
  EXPECT_EQ(bytes.size(), 84 + 50 * std::size_t(count));
  for (std::uint32_t t = 0; t < count; ++t) {
    float v[12];
    std::memcpy(v, bytes.data() + 84 + 50 * std::size_t(t), sizeof v);
    stl.normals.push_back({v[0], v[1], v[2]});
    stl.triangles.push_back({{{v[3], v[4], v[5]}, {v[6], v[7], v[8]}, {v[9], v[10], v[11]}}});
  }
  return stl;
}

TEST(PrintFiles, TheBlockIsWatertightWithOutwardNormalsAndItsVolume) {
  const Surface s = test_surface();
  const PrintOptions o;
  const fs::path path = fs::temp_directory_path() / ("biscale_print_" + std::to_string(::getpid()) + ".stl");
  const StlSummary summary = write_print_stl(path, s, o);
  const Stl stl = read_stl(path);
  fs::remove(path);
  ASSERT_EQ(stl.triangles.size(), summary.triangles);
  // Every directed edge once, and its reverse once: closed, consistently
  // oriented shells.
  std::map<std::pair<std::array<float, 3>, std::array<float, 3>>, int> edges;
  for (const auto& t : stl.triangles)
    for (int k = 0; k < 3; ++k) ++edges[{t[std::size_t(k)], t[std::size_t((k + 1) % 3)]}];
  std::size_t bad = 0;
  for (const auto& [edge, count] : edges) {
    const auto reverse = edges.find({edge.second, edge.first});
    if (count != 1 || reverse == edges.end() || reverse->second != 1) ++bad;
  }
  EXPECT_EQ(bad, 0u) << "of " << edges.size() << " directed edges";
  // Stored normals agree with the winding.
  for (std::size_t t = 0; t < stl.triangles.size(); ++t) {
    const auto& [a, b, c] = stl.triangles[t];
    const Vec3 pa(a[0], a[1], a[2]), pb(b[0], b[1], b[2]), pc(c[0], c[1], c[2]);
    const Vec3 n = (pb - pa).cross(pc - pa);
    if (n.norm() > 0) {
      EXPECT_GT(n.normalized().dot(Vec3(stl.normals[t][0], stl.normals[t][1], stl.normals[t][2])), 0.99);
    }
  }
  // The volume: the block's top grid (the surface lifted onto the base,
  // the margin flat at the base) integrated cell by cell over the floor, plus
  // the scale's bars, from the layout and the surface.
  const PrintLayout l = print_layout(s, o);
  const double p = s.geometry.pitch_mm;
  const int columns = l.cells_left + s.columns() + l.cells_right, rows = l.cells_below + s.rows() + l.cells_above;
  const auto z = [&](int i, int j) {
    const int si = i - l.cells_left, sj = j - l.cells_below;
    return si >= 0 && sj >= 0 && si < s.columns() && sj < s.rows() ? s.height_at(si, sj) + l.z_lift : o.base_mm;
  };
  // Each prism under a facet: its area times its corners' mean height.
  double block = 0.0;
  for (int j = 0; j + 1 < rows; ++j)
    for (int i = 0; i + 1 < columns; ++i) {
      const int si = i - l.cells_left, sj = j - l.cells_below;
      const bool falling = si >= 0 && sj >= 0 && si + 1 < s.columns() && sj + 1 < s.rows() &&
                           s.diagonal_at(si, sj) == Diagonal::falling;
      const double z00 = z(i, j), z10 = z(i + 1, j), z11 = z(i + 1, j + 1), z01 = z(i, j + 1);
      block += 0.5 * p * p *
               (falling ? (z00 + z10 + z01) / 3 + (z10 + z11 + z01) / 3 : (z00 + z10 + z11) / 3 + (z00 + z11 + z01) / 3);
    }
  double bars = 0.0;
  for (const charts::VernierMark& m : charts::vernier_marks(o.vernier, o.vernier.geometry_interval_px))
    bars += 2 * (o.vernier.bar_width_px * l.pixel_mm) * (m.length_px * l.pixel_mm) * o.vernier.ridge_height_mm;
  const double want = block + bars;
  EXPECT_NEAR((l.x_max - l.x_min) * (l.y_max - l.y_min), (columns - 1) * (rows - 1) * p * p, 1e-9);
  std::printf("STL: %llu triangles, volume %.4f mm^3 (expected %.4f)\n",
              static_cast<unsigned long long>(summary.triangles), summary.volume_mm3, want);
  EXPECT_NEAR(summary.volume_mm3, want, 1e-5 * want);
  EXPECT_NEAR(summary.min[2], 0.0, 1e-6);
  EXPECT_NEAR(
      summary.max[2],
      std::max(o.base_mm + o.vernier.ridge_height_mm, l.z_lift + *std::max_element(s.heights.begin(), s.heights.end())),
      1e-5);
}

TEST(PrintFiles, TheInkImageHoldsEachFacetsInkAndTheColourScale) {
  const Surface s = test_surface();
  const PrintOptions o;
  const std::vector<std::string> channels{"R", "G", "B", "W"};
  const charts::InkImage image = print_ink_image(s, channels, o);
  const PrintLayout l = print_layout(s, o);
  ASSERT_EQ(image.coverage.width, l.image_width);
  EXPECT_EQ(image.dpi, 1440.0);
  // The centroid of every facet (its cell split along its diagonal) lands on
  // a pixel holding its ink.
  const int n = s.geometry.n_h;
  std::size_t checked = 0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      for (int f = 0; f < s.geometry.facet_count(); ++f) {
        const HeightField flat = HeightField::flat(s.geometry, s.diagonal_at(x * n + f / 2 % n, y * n + f / 2 / n));
        Vec3 centroid = Vec3::Zero();
        for (const Vec3& v : flat.facet_vertices(f)) centroid += v / 3.0;
        const double mx = x * n * s.geometry.pitch_mm + centroid.x(), my = y * n * s.geometry.pitch_mm + centroid.y();
        const int c = int((mx - l.x_min) / l.pixel_mm), r = int((l.y_max - my) / l.pixel_mm);
        const std::size_t at =
            ((std::size_t(y) * 3 + std::size_t(x)) * std::size_t(flat.facet_count()) + std::size_t(f)) * 4;
        for (int k = 0; k < 4; ++k) EXPECT_EQ(image.coverage.at(c, r, k), s.inks[at + std::size_t(k)]);
        ++checked;
      }
  EXPECT_EQ(checked, 300u);
  // Mark 0 of the x scale: full coverage of every ink but the light one.
  const auto marks = charts::vernier_marks(o.vernier, o.vernier.colour_interval_px);
  const charts::VernierMark& zero = marks[std::size_t(o.vernier.marks)];
  const int c = l.x_strip_px[0] + zero.position_px, r = l.x_strip_px[1] + o.vernier.margin_px + 1;
  EXPECT_EQ(image.coverage.at(c, r, 0), 255);
  EXPECT_EQ(image.coverage.at(c, r, 3), 0);
  EXPECT_EQ(image.coverage.at(c + o.vernier.bar_width_px + 1, r, 0), 0);  // between the bars: no ink
  // Another gamut's channels are refused.
  EXPECT_THROW(print_ink_image(s, {"C", "M", "Y"}, o), Error);
  PrintOptions bad = o;
  bad.base_mm = 0.0;
  EXPECT_THROW(bad.validate(), Error);
}

TEST(PrintFiles, The3mfModelHoldsTheSameMeshColouredByItsInks) {
  using namespace NMR;
  const Surface s = test_surface();
  const PrintOptions o;
  const fs::path dir = fs::temp_directory_path() / ("biscale_print3mf_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const StlSummary stl = write_print_stl(dir / "print.stl", s, o);
  write_print_3mf(dir / "print.3mf", s, sample_gamut(), o);
  // Read back with lib3mf's own reader.
  PLib3MFModel* model = nullptr;
  ASSERT_EQ(lib3mf_createmodel(&model), LIB3MF_OK);
  PLib3MFModelReader* reader = nullptr;
  ASSERT_EQ(lib3mf_model_queryreader(model, "3mf", &reader), LIB3MF_OK);
  ASSERT_EQ(lib3mf_reader_readfromfileutf8(reader, (dir / "print.3mf").string().c_str()), LIB3MF_OK);
  PLib3MFModelResourceIterator* meshes = nullptr;
  ASSERT_EQ(lib3mf_model_getmeshobjects(model, &meshes), LIB3MF_OK);
  BOOL more = false;
  ASSERT_EQ(lib3mf_resourceiterator_movenext(meshes, &more), LIB3MF_OK);
  ASSERT_TRUE(more);
  PLib3MFModelResource* mesh = nullptr;
  ASSERT_EQ(lib3mf_resourceiterator_getcurrent(meshes, &mesh), LIB3MF_OK);
  DWORD triangles = 0, vertices = 0;
  lib3mf_meshobject_gettrianglecount(mesh, &triangles);
  lib3mf_meshobject_getvertexcount(mesh, &vertices);
  EXPECT_EQ(triangles, stl.triangles);
  // Indexed: the block's grid and floor centre, 8 corners per bar.
  const PrintLayout l = print_layout(s, o);
  const int columns = l.cells_left + s.columns() + l.cells_right, rows = l.cells_below + s.rows() + l.cells_above;
  const std::size_t bars = 2 * (2 * std::size_t(o.vernier.marks) + 1);
  EXPECT_EQ(vertices, std::size_t(columns * rows) + 2 * std::size_t(columns + rows - 2) + 1 + 8 * bars);
  // The first surface facet (pixel 0's facet 0, at the top grid's cell of the
  // surface's corner) has its ink's colour; a margin facet no ink's.
  PLib3MFPropertyHandler* properties = nullptr;
  ASSERT_EQ(lib3mf_meshobject_createpropertyhandler(mesh, &properties), LIB3MF_OK);
  InkColours colours(sample_gamut());
  const auto srgb = [](double v) {
    const double c = std::clamp(v, 0.0, 1.0);
    return int(std::lround(255.0 * (c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055)));
  };
  const auto expect_colour = [&](DWORD triangle, const Rgb& albedo) {
    MODELMESH_TRIANGLECOLOR_SRGB got{};
    ASSERT_EQ(lib3mf_propertyhandler_getcolor(properties, triangle, &got), LIB3MF_OK);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(got.m_Colors[k].m_Red, srgb(albedo[0]));
      EXPECT_EQ(got.m_Colors[k].m_Green, srgb(albedo[1]));
      EXPECT_EQ(got.m_Colors[k].m_Blue, srgb(albedo[2]));
    }
  };
  expect_colour(DWORD(2 * (l.cells_below * (columns - 1) + l.cells_left)),
                colours.albedo(std::span(s.inks).subspan(0, 4)));
  expect_colour(0, colours.albedo({}));
  for (void* handle : {properties, mesh, meshes, reader, model}) lib3mf_release(static_cast<PLib3MFBase*>(handle));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace biscale::mapping
