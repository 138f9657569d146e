#include "biscale/mapping/print_files.hpp"

#include <Model/COM/NMR_DLLInterfaces.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"

namespace biscale::mapping {
namespace {

// Binary STL: 80-byte header, uint32 count, then per triangle its normal,
// three vertices (float32) and a uint16 attribute count.
class StlStream {
 public:
  explicit StlStream(const std::filesystem::path& path) : out_(path, std::ios::binary) {
    if (!out_) throw Error(path.string() + ": cannot be written");
    char header[80] = {};
    std::snprintf(header, sizeof header, "biscale print, millimetres");
    out_.write(header, sizeof header);
    const std::uint32_t zero = 0;
    out_.write(reinterpret_cast<const char*>(&zero), sizeof zero);
  }

  void triangle(const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 n = (b - a).cross(c - a);
    const double len = n.norm();
    const float v[12] = {float(len > 0 ? n.x() / len : 0),
                         float(len > 0 ? n.y() / len : 0),
                         float(len > 0 ? n.z() / len : 0),
                         float(a.x()),
                         float(a.y()),
                         float(a.z()),
                         float(b.x()),
                         float(b.y()),
                         float(b.z()),
                         float(c.x()),
                         float(c.y()),
                         float(c.z())};
    out_.write(reinterpret_cast<const char*>(v), sizeof v);
    const std::uint16_t attributes = 0;
    out_.write(reinterpret_cast<const char*>(&attributes), sizeof attributes);
    // The volume and bounds of what is written (as float32, what a reader gets).
    const Vec3 fa(v[3], v[4], v[5]), fb(v[6], v[7], v[8]), fc(v[9], v[10], v[11]);
    summary_.volume_mm3 += fa.dot(fb.cross(fc)) / 6.0;
    for (const Vec3& p : {fa, fb, fc})
      for (int k = 0; k < 3; ++k) {
        summary_.min[std::size_t(k)] = summary_.triangles == 0 ? p[k] : std::min(summary_.min[std::size_t(k)], p[k]);
        summary_.max[std::size_t(k)] = summary_.triangles == 0 ? p[k] : std::max(summary_.max[std::size_t(k)], p[k]);
      }
    ++summary_.triangles;
  }
  void quad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {  // counter-clockwise seen from outside
    triangle(a, b, c);
    triangle(a, c, d);
  }

  StlSummary finish(const std::filesystem::path& path) {
    if (summary_.triangles > 0xffffffffull) throw Error(path.string() + ": more triangles than STL can count");
    const auto count = std::uint32_t(summary_.triangles);
    out_.seekp(80);
    out_.write(reinterpret_cast<const char*>(&count), sizeof count);
    out_.close();
    if (!out_) throw Error(path.string() + ": write failed (disk full?)");
    return summary_;
  }

 private:
  std::ofstream out_;
  StlSummary summary_;
};

int cells_for(double mm, double pitch) { return int(std::ceil(mm / pitch - 1e-9)); }

// The colour scale's strip across its axis, pixels.
int strip_px(const charts::VernierOptions& options) { return options.bar_length_px * 3 / 2 + 2 * options.margin_px; }

}  // namespace

void PrintOptions::validate() const {
  if (!(base_mm >= 0.5 && base_mm <= 100.0))
    throw Error("print: the base must be 0.5 to 100 mm thick, not " + std::to_string(base_mm));
  vernier.validate();
  if (!(vernier.dpi >= 72.0 && vernier.dpi <= 9600.0))
    throw Error("print: the printer's resolution must be 72 to 9600 dpi, not " + std::to_string(vernier.dpi));
}

PrintLayout print_layout(const Surface& s, const PrintOptions& options) {
  options.validate();
  s.validate();
  PrintLayout l;
  const double p = s.geometry.pitch_mm, px = 25.4 / options.vernier.dpi;
  l.pixel_mm = px;
  l.surface_w_mm = (s.columns() - 1) * p;
  l.surface_h_mm = (s.rows() - 1) * p;
  const double strip = strip_px(options.vernier) * px, extent = options.vernier.extent_px() * px;
  l.cells_left = l.cells_below = cells_for(strip, p);
  l.cells_right = std::max(0, cells_for(extent - l.surface_w_mm, p));
  // The y scale runs down from the block's top edge.
  l.cells_above = std::max(0, cells_for(extent - l.surface_h_mm - l.cells_below * p, p));
  l.x_min = -l.cells_left * p;
  l.y_min = -l.cells_below * p;
  l.x_max = l.surface_w_mm + l.cells_right * p;
  l.y_max = l.surface_h_mm + l.cells_above * p;
  l.z_lift = options.base_mm - *std::min_element(s.heights.begin(), s.heights.end());
  l.image_width = int(std::ceil((l.x_max - l.x_min) / px - 1e-9));
  l.image_height = int(std::ceil((l.y_max - l.y_min) / px - 1e-9));
  if (double(l.image_width) * double(l.image_height) > 4e9)
    throw Error("print: the ink image would be " + std::to_string(l.image_width) + " x " +
                std::to_string(l.image_height) + " pixels; lower --dpi");
  // The x strip's top edge on y = 0 from x = 0; the y strip's left edge on
  // the block's, its top on the block's top.
  l.x_strip_px = {int(std::lround((0.0 - l.x_min) / px)), int(std::lround((l.y_max - 0.0) / px))};
  l.y_strip_px = {0, 0};
  return l;
}

void for_each_print_triangle(const Surface& s, const PrintOptions& options, const PrintTriangle& visit) {
  const PrintLayout l = print_layout(s, options);
  const double p = s.geometry.pitch_mm;
  const int n = s.geometry.n_h, facets = 2 * n * n, nc = s.channels;
  const int columns = l.cells_left + s.columns() + l.cells_right, rows = l.cells_below + s.rows() + l.cells_above;
  // The top grid's vertex (i, j): the surface's where it lies, the margin's
  // flat base elsewhere.
  const auto top = [&](int i, int j) {
    const int si = i - l.cells_left, sj = j - l.cells_below;
    const double z =
        si >= 0 && sj >= 0 && si < s.columns() && sj < s.rows() ? s.height_at(si, sj) + l.z_lift : options.base_mm;
    return Vec3(l.x_min + i * p, l.y_min + j * p, z);
  };
  const auto floor_at = [&](int i, int j) { return Vec3(l.x_min + i * p, l.y_min + j * p, 0.0); };
  const std::span<const std::uint8_t> none;
  const auto quad = [&](const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    visit(a, b, c, none);
    visit(a, c, d, none);
  };
  // Top: the height field's facets, each cell split along its diagonal
  // (height_field.hpp); the flat base around the surface along the rising one.
  for (int j = 0; j + 1 < rows; ++j)
    for (int i = 0; i + 1 < columns; ++i) {
      const int si = i - l.cells_left, sj = j - l.cells_below;
      std::array<std::span<const std::uint8_t>, 2> ink = {none, none};
      Diagonal diagonal = Diagonal::rising;
      if (si >= 0 && sj >= 0 && si + 1 < s.columns() && sj + 1 < s.rows()) {
        const std::size_t pixel = std::size_t(sj / n) * std::size_t(s.width) + std::size_t(si / n);
        const std::size_t facet = pixel * std::size_t(facets) + std::size_t(2 * ((sj % n) * n + si % n));
        for (std::size_t k = 0; k < 2; ++k)
          ink[k] = std::span(s.inks).subspan((facet + k) * std::size_t(nc), std::size_t(nc));
        diagonal = s.diagonal_at(si, sj);
      }
      for (int k = 0; k < 2; ++k) {
        const auto c = cell_facet_corners(diagonal, k);
        visit(top(i + c[0][0], j + c[0][1]), top(i + c[1][0], j + c[1][1]), top(i + c[2][0], j + c[2][1]),
              ink[std::size_t(k)]);
      }
    }
  // Walls.
  for (int i = 0; i + 1 < columns; ++i) {
    quad(floor_at(i, 0), floor_at(i + 1, 0), top(i + 1, 0), top(i, 0));                              // -y
    quad(floor_at(i + 1, rows - 1), floor_at(i, rows - 1), top(i, rows - 1), top(i + 1, rows - 1));  // +y
  }
  for (int j = 0; j + 1 < rows; ++j) {
    quad(floor_at(0, j + 1), floor_at(0, j), top(0, j), top(0, j + 1));                                          // -x
    quad(floor_at(columns - 1, j), floor_at(columns - 1, j + 1), top(columns - 1, j + 1), top(columns - 1, j));  // +x
  }
  // Bottom: a fan from its centre over the walls' bottom edges, seen from -z.
  const Vec3 centre(0.5 * (l.x_min + l.x_max), 0.5 * (l.y_min + l.y_max), 0.0);
  for (int i = 0; i + 1 < columns; ++i) {
    visit(centre, floor_at(i + 1, 0), floor_at(i, 0), none);
    visit(centre, floor_at(i, rows - 1), floor_at(i + 1, rows - 1), none);
  }
  for (int j = 0; j + 1 < rows; ++j) {
    visit(centre, floor_at(0, j), floor_at(0, j + 1), none);
    visit(centre, floor_at(columns - 1, j + 1), floor_at(columns - 1, j), none);
  }
  // The geometry scale's bars: boxes on the margin, at the colour scale's
  // places in the ink image (pixel edges), marks at the geometry interval.
  const charts::VernierOptions& v = options.vernier;
  const double z0 = options.base_mm, z1 = options.base_mm + v.ridge_height_mm;
  const auto box = [&](double xa, double xb, double ya, double yb) {
    const Vec3 a(xa, ya, z0), b(xb, ya, z0), c(xb, yb, z0), d(xa, yb, z0);
    const Vec3 e(xa, ya, z1), f(xb, ya, z1), g(xb, yb, z1), h(xa, yb, z1);
    quad(a, d, c, b);  // bottom
    quad(e, f, g, h);  // top
    quad(a, b, f, e);
    quad(b, c, g, f);
    quad(c, d, h, g);
    quad(d, a, e, h);
  };
  const auto x_of = [&](double column) { return l.x_min + column * l.pixel_mm; };
  const auto y_of = [&](double row) { return l.y_max - row * l.pixel_mm; };
  for (const charts::VernierMark& m : charts::vernier_marks(v, v.geometry_interval_px)) {
    const auto [cx, rx] = l.x_strip_px;  // along x: bar columns from its position, rows from the margin
    box(x_of(cx + m.position_px), x_of(cx + m.position_px + v.bar_width_px), y_of(rx + v.margin_px + m.length_px),
        y_of(rx + v.margin_px));
    const auto [cy, ry] = l.y_strip_px;  // along y: rows from its position, columns from the margin
    box(x_of(cy + v.margin_px), x_of(cy + v.margin_px + m.length_px), y_of(ry + m.position_px + v.bar_width_px),
        y_of(ry + m.position_px));
  }
}

StlSummary write_print_stl(const std::filesystem::path& path, const Surface& s, const PrintOptions& options) {
  StlSummary summary;
  write_file_atomically(path, [&](const std::filesystem::path& tmp) {
    StlStream stl(tmp);
    for_each_print_triangle(
        s, options,
        [&](const Vec3& a, const Vec3& b, const Vec3& c, std::span<const std::uint8_t>) { stl.triangle(a, b, c); });
    summary = stl.finish(tmp);
  });
  return summary;
}

Rgb InkColours::albedo(std::span<const std::uint8_t> ink) {
  std::vector<std::uint8_t> key(ink.begin(), ink.end());
  if (key.empty()) key.assign(gamut_.data().channels.size(), 0);
  if (const auto it = known_.find(key); it != known_.end()) return it->second;
  const Eigen::VectorXd w = gamut_.weights_of(key).weights;
  Rgb kd = Rgb::Zero();
  for (std::size_t m = 0; m < gamut_.data().basis.size(); ++m) kd += w[Eigen::Index(m)] * gamut_.data().basis[m].kd;
  return known_[key] = kd;
}

void write_print_3mf(const std::filesystem::path& path, const Surface& s, const gamut::Gamut& gamut,
                     const PrintOptions& options) {
  using namespace NMR;
  // Indexed vertices: the mesh's coincide exactly (the same float32 values).
  std::map<std::array<float, 3>, DWORD> index;
  std::vector<MODELMESHVERTEX> vertices;
  std::vector<MODELMESHTRIANGLE> triangles;
  std::vector<std::array<BYTE, 3>> colours;
  InkColours inks(gamut);
  const auto vertex = [&](const Vec3& p) {
    const std::array<float, 3> key{float(p.x()), float(p.y()), float(p.z())};
    const auto [it, added] = index.emplace(key, DWORD(vertices.size()));
    if (added) vertices.push_back({{key[0], key[1], key[2]}});
    return it->second;
  };
  const auto srgb = [](double linear) {
    const double c = std::clamp(linear, 0.0, 1.0);
    return BYTE(std::lround(255.0 * (c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055)));
  };
  for_each_print_triangle(s, options,
                          [&](const Vec3& a, const Vec3& b, const Vec3& c, std::span<const std::uint8_t> ink) {
                            triangles.push_back({{vertex(a), vertex(b), vertex(c)}});
                            const Rgb albedo = inks.albedo(ink);
                            colours.push_back({srgb(albedo[0]), srgb(albedo[1]), srgb(albedo[2])});
                          });
  if (vertices.size() > 0xffffffffu || triangles.size() > 0xffffffffu)
    throw Error(path.string() + ": the mesh is too large for 3MF's 32-bit indices");
  // lib3mf's C interface: every call returns 0 on success; the object's
  // last error says why not.
  const auto check = [&](LIB3MFRESULT result, PLib3MFBase* object, const char* what) {
    if (result == LIB3MF_OK) return;
    DWORD code = 0;
    LPCSTR message = nullptr;
    std::string why;
    if (object && lib3mf_getlasterror(object, &code, &message) == LIB3MF_OK && message)
      why = std::string(": ") + message;
    throw Error(path.string() + ": lib3mf failed to " + what + why);
  };
  PLib3MFModel* model = nullptr;
  check(lib3mf_createmodel(&model), nullptr, "create a model");
  const std::unique_ptr<PLib3MFBase, decltype(&lib3mf_release)> model_guard(model, &lib3mf_release);
  check(lib3mf_model_setunit(model, MODELUNIT_MILLIMETER), model, "set millimetres");
  PLib3MFModelMeshObject* mesh = nullptr;
  check(lib3mf_model_addmeshobject(model, &mesh), model, "add the mesh");
  const std::unique_ptr<PLib3MFBase, decltype(&lib3mf_release)> mesh_guard(mesh, &lib3mf_release);
  check(lib3mf_object_setnameutf8(mesh, "biscale print"), mesh, "name the mesh");
  check(lib3mf_meshobject_setgeometry(mesh, vertices.data(), DWORD(vertices.size()), triangles.data(),
                                      DWORD(triangles.size())),
        mesh, "set the mesh's geometry");
  // The object's default colour (3MF wants one beside triangle colours): no ink's.
  PLib3MFDefaultPropertyHandler* defaults = nullptr;
  check(lib3mf_object_createdefaultpropertyhandler(mesh, &defaults), mesh, "create the default colour");
  const std::unique_ptr<PLib3MFBase, decltype(&lib3mf_release)> defaults_guard(defaults, &lib3mf_release);
  const Rgb bare = inks.albedo({});
  check(lib3mf_defaultpropertyhandler_setcolorrgb(defaults, srgb(bare[0]), srgb(bare[1]), srgb(bare[2])), defaults,
        "set the default colour");
  PLib3MFPropertyHandler* properties = nullptr;
  check(lib3mf_meshobject_createpropertyhandler(mesh, &properties), mesh, "create the colours");
  const std::unique_ptr<PLib3MFBase, decltype(&lib3mf_release)> properties_guard(properties, &lib3mf_release);
  for (std::size_t t = 0; t < colours.size(); ++t)
    check(lib3mf_propertyhandler_setsinglecolorrgb(properties, DWORD(t), colours[t][0], colours[t][1], colours[t][2]),
          properties, "colour a triangle");
  PLib3MFModelBuildItem* item = nullptr;
  check(lib3mf_model_addbuilditem(model, mesh, nullptr, &item), model, "add the build item");
  const std::unique_ptr<PLib3MFBase, decltype(&lib3mf_release)> item_guard(item, &lib3mf_release);
  PLib3MFModelWriter* writer = nullptr;
  check(lib3mf_model_querywriter(model, "3mf", &writer), model, "make a writer");
  const std::unique_ptr<PLib3MFBase, decltype(&lib3mf_release)> writer_guard(writer, &lib3mf_release);
  write_file_atomically(path, [&](const std::filesystem::path& tmp) {
    check(lib3mf_writer_writetofileutf8(writer, tmp.string().c_str()), writer, "write the file");
  });
}

charts::InkImage print_ink_image(const Surface& s, const std::vector<std::string>& channels,
                                 const PrintOptions& options) {
  const PrintLayout l = print_layout(s, options);
  if (int(channels.size()) != s.channels)
    throw Error("print: the surface has " + std::to_string(s.channels) + " ink channels, the gamut " +
                std::to_string(channels.size()));
  const int nc = s.channels, n = s.geometry.n_h, facets = 2 * n * n;
  const double p = s.geometry.pitch_mm;
  charts::InkImage image;
  image.channels = channels;
  image.dpi = options.vernier.dpi;
  image.coverage = Image<std::uint8_t>(l.image_width, l.image_height, nc, 0);
  for (int r = 0; r < l.image_height; ++r)
    for (int c = 0; c < l.image_width; ++c) {
      // The pixel's centre on the surface, in cells.
      const double u = (l.x_min + (c + 0.5) * l.pixel_mm) / p, w = (l.y_max - (r + 0.5) * l.pixel_mm) / p;
      const int ci = int(std::floor(u)), cj = int(std::floor(w));
      if (u < 0.0 || w < 0.0 || ci >= s.columns() - 1 || cj >= s.rows() - 1) continue;
      const int facet = 2 * ((cj % n) * n + ci % n) + cell_facet_at(s.diagonal_at(ci, cj), u - ci, w - cj);
      const std::size_t pixel = std::size_t(cj / n) * std::size_t(s.width) + std::size_t(ci / n);
      const std::uint8_t* ink = s.inks.data() + (pixel * std::size_t(facets) + std::size_t(facet)) * std::size_t(nc);
      std::copy(ink, ink + nc, &image.coverage.at(c, r, 0));
    }
  for (bool along_x : {true, false}) {
    const charts::InkImage strip = charts::vernier_colour_image(options.vernier, channels, options.light_ink, along_x);
    const auto [c0, r0] = along_x ? l.x_strip_px : l.y_strip_px;
    for (int r = 0; r < strip.coverage.height; ++r)
      for (int c = 0; c < strip.coverage.width; ++c)
        if (c0 + c < l.image_width && r0 + r < l.image_height)
          for (int k = 0; k < nc; ++k)
            image.coverage.at(c0 + c, r0 + r, k) =
                std::max(image.coverage.at(c0 + c, r0 + r, k), strip.coverage.at(c, r, k));
  }
  return image;
}

}  // namespace biscale::mapping
