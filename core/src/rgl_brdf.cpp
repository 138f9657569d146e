// Reader and evaluator of the RGL "tensor_file" format.
//
// The tables are piecewise-bilinear functions on [0,1]^2 whose grids may
// depend on up to three extra parameters (phi_i, theta_i, channel), between
// whose sample values they are interpolated linearly. The VNDF table is a
// sampling density: each parameter slice is normalized to unit integral and
// we need the inverse of its marginal/conditional warp, i.e. its cumulative
// distribution: first along x given y, then the marginal along y.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <span>

#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
#include "biscale/core/measured_brdf.hpp"

namespace biscale {
namespace {

struct TensorField {
  std::uint8_t dtype = 0;
  std::vector<std::uint64_t> shape;
  std::uint64_t offset = 0;
};

constexpr std::uint8_t kUInt8 = 1, kFloat32 = 10;

std::size_t dtype_size(std::uint8_t t) {
  static constexpr std::array<std::size_t, 12> sizes{0, 1, 1, 2, 2, 4, 4, 8, 8, 2, 4, 8};
  return t < sizes.size() ? sizes[t] : 0;
}

std::string shape_text(const std::vector<std::uint64_t>& shape) {
  std::string s;
  for (std::uint64_t e : shape) s += (s.empty() ? "" : " x ") + std::to_string(e);
  return s.empty() ? "scalar" : s;
}

/// Parses the header of a tensor file and checks that every field lies inside it.
std::map<std::string, TensorField> parse_tensor_file(const std::string& bytes, const std::string& where) {
  std::size_t pos = 0;
  auto need = [&](std::size_t n, const char* what) {
    if (pos + n > bytes.size()) throw Error(where + ": truncated tensor file while reading " + what);
  };
  auto read = [&](auto& value, const char* what) {
    need(sizeof value, what);
    std::memcpy(&value, bytes.data() + pos, sizeof value);
    pos += sizeof value;
  };
  need(12, "the magic");
  if (std::memcmp(bytes.data(), "tensor_file\0", 12) != 0)
    throw Error(where + ": not an RGL tensor file (the magic 'tensor_file' is missing)");
  pos = 12;
  std::uint8_t major = 0, minor = 0;
  read(major, "the version");
  read(minor, "the version");
  if (major != 1)
    throw Error(where + ": tensor file version " + std::to_string(major) + "." + std::to_string(minor) +
                " is not supported (expected 1.x)");
  std::uint32_t count = 0;
  read(count, "the field count");
  if (count > 1024) throw Error(where + ": implausible field count " + std::to_string(count));
  std::map<std::string, TensorField> fields;
  for (std::uint32_t f = 0; f < count; ++f) {
    std::uint16_t name_len = 0, ndim = 0;
    read(name_len, "a field name");
    need(name_len, "a field name");
    std::string name(bytes.data() + pos, name_len);
    pos += name_len;
    TensorField field;
    read(ndim, "a field's dimensions");
    read(field.dtype, "a field's type");
    read(field.offset, "a field's offset");
    if (ndim > 8) throw Error(where + ": field '" + name + "' has " + std::to_string(ndim) + " dimensions");
    const std::size_t es = dtype_size(field.dtype);
    if (es == 0) throw Error(where + ": field '" + name + "' has unknown data type " + std::to_string(field.dtype));
    // The byte count, checked against the file's real length as it grows:
    // no product of extents may wrap around.
    std::uint64_t count_bytes = es;
    bool empty = false;
    for (std::uint16_t d = 0; d < ndim; ++d) {
      std::uint64_t extent = 0;
      read(extent, "a field's shape");
      field.shape.push_back(extent);
      if (extent == 0) empty = true;
      if (!empty && count_bytes > bytes.size() / extent)
        throw Error(where + ": field '" + name + "' (shape " + shape_text(field.shape) +
                    ") is larger than the file (truncated?)");
      count_bytes *= extent;
    }
    if (empty) count_bytes = 0;
    if (field.offset > bytes.size() || count_bytes > bytes.size() - field.offset)
      throw Error(where + ": field '" + name + "' extends past the end of the file (truncated?)");
    fields[name] = std::move(field);
  }
  return fields;
}

/// A piecewise-bilinear table on [0,1]^2 (size_x columns, size_y rows),
/// interpolated linearly in extra parameters. With `density`, each slice is
/// normalized to unit integral and its cumulative tables are built for invert().
class WarpTable {
 public:
  WarpTable() = default;
  WarpTable(std::vector<float> data, int size_x, int size_y, std::vector<std::vector<float>> params, bool density)
      : data_(std::move(data)), sx_(size_x), sy_(size_y), params_(std::move(params)) {
    const std::size_t n = std::size_t(sx_) * sy_;
    slices_ = data_.size() / n;
    if (!density) return;
    conditional_.assign(data_.size(), 0.0f);
    marginal_.assign(slices_ * sy_, 0.0f);
    for (std::size_t s = 0; s < slices_; ++s) {
      float* d = data_.data() + s * n;
      float* c = conditional_.data() + s * n;
      float* m = marginal_.data() + s * sy_;
      for (int y = 0; y < sy_; ++y) {
        double sum = 0.0;
        for (int x = 0; x + 1 < sx_; ++x) {
          sum += 0.5 * (double(d[y * sx_ + x]) + d[y * sx_ + x + 1]);
          c[y * sx_ + x + 1] = float(sum);
        }
      }
      double sum = 0.0;
      for (int y = 0; y + 1 < sy_; ++y) {
        sum += 0.5 * (double(c[y * sx_ + sx_ - 1]) + c[(y + 1) * sx_ + sx_ - 1]);
        m[y + 1] = float(sum);
      }
      const double norm = sum > 0.0 ? 1.0 / sum : 0.0;
      for (std::size_t k = 0; k < n; ++k) {
        d[k] = float(d[k] * norm);
        c[k] = float(c[k] * norm);
      }
      for (int y = 0; y < sy_; ++y) m[y] = float(m[y] * norm);
    }
  }

  /// Bilinear value at u in [0,1]^2 for the given parameter values.
  double eval(Eigen::Vector2d u, std::span<const double> param) const {
    const Slices sl = slices(param);
    const Patch p = patch(u);
    const auto [v00, v10, v01, v11] = corners(sl, p);
    const double wx = p.frac.x(), wy = p.frac.y();
    return (1 - wy) * ((1 - wx) * v00 + wx * v10) + wy * ((1 - wx) * v01 + wx * v11);
  }

  /// The cumulative distribution of the density at u: the inverse of the
  /// marginal/conditional sampling warp.
  Eigen::Vector2d invert(Eigen::Vector2d u, std::span<const double> param) const {
    const Slices sl = slices(param);
    const Patch p = patch(u);
    const std::size_t n = std::size_t(sx_) * sy_;
    const auto [v00, v10, v01, v11] = corners(sl, p);
    const double wx = p.frac.x(), wy = p.frac.y();
    // Density along x at this y, linear within the patch: c0 + t (c1 - c0).
    const double c0 = (1 - wy) * v00 + wy * v01, c1 = (1 - wy) * v10 + wy * v11;
    double x = wx * (c0 + 0.5 * wx * (c1 - c0));
    x += (1 - wy) * lookup(conditional_, sl, n, p.index) + wy * lookup(conditional_, sl, n, p.index + sx_);
    const std::size_t row = std::size_t(p.cell_y) * sx_;
    const double r0 = lookup(conditional_, sl, n, row + sx_ - 1);
    const double r1 = lookup(conditional_, sl, n, row + 2 * sx_ - 1);
    const double total = (1 - wy) * r0 + wy * r1;
    x = total > 0.0 ? x / total : wx;
    double y = wy * (r0 + 0.5 * wy * (r1 - r0));
    y += lookup(marginal_, sl, sy_, p.cell_y);
    return {x, y};
  }

 private:
  struct Slices {
    std::array<std::size_t, 8> index{};
    std::array<double, 8> weight{};
    int count = 1;
  };
  struct Patch {
    std::size_t index;
    int cell_y;
    Eigen::Vector2d frac;
  };

  // A NaN coordinate (from a table whose sums vanish) reads the first cell.
  static double unit(double v) { return v > 0.0 ? std::min(v, 1.0) : 0.0; }

  Patch patch(const Eigen::Vector2d& u) const {
    const double px = unit(u.x()) * (sx_ - 1);
    const double py = unit(u.y()) * (sy_ - 1);
    const int cx = std::min(int(px), sx_ - 2), cy = std::min(int(py), sy_ - 2);
    return {std::size_t(cy) * sx_ + cx, cy, {px - cx, py - cy}};
  }

  // The (up to 8) parameter slices around `param` and their weights; the
  // first parameter varies slowest, as in the file.
  Slices slices(std::span<const double> param) const {
    Slices s;
    s.index[0] = 0;
    s.weight[0] = 1.0;
    for (std::size_t d = 0; d < params_.size(); ++d) {
      const auto& values = params_[d];
      const int size = int(values.size());
      int k = 0;
      double w1 = 0.0;
      if (size > 1) {
        k = int(std::upper_bound(values.begin(), values.end() - 1, float(param[d])) - values.begin()) - 1;
        k = std::clamp(k, 0, size - 2);
        w1 = std::clamp((param[d] - values[k]) / (double(values[k + 1]) - values[k]), 0.0, 1.0);
      }
      const int old = s.count;
      for (int c = 0; c < old; ++c) {
        s.index[c] = s.index[c] * size + k;
        if (size > 1) {
          s.index[old + c] = s.index[c] + 1;
          s.weight[old + c] = s.weight[c] * w1;
          s.weight[c] *= 1.0 - w1;
        }
      }
      if (size > 1) s.count = 2 * old;
    }
    return s;
  }

  // The data at the patch's corners (x0,y0), (x1,y0), (x0,y1), (x1,y1).
  std::array<double, 4> corners(const Slices& sl, const Patch& p) const {
    const std::size_t n = std::size_t(sx_) * sy_;
    return {lookup(data_, sl, n, p.index), lookup(data_, sl, n, p.index + 1), lookup(data_, sl, n, p.index + sx_),
            lookup(data_, sl, n, p.index + sx_ + 1)};
  }

  static double lookup(const std::vector<float>& table, const Slices& s, std::size_t slice_size, std::size_t i) {
    double v = 0.0;
    for (int c = 0; c < s.count; ++c) v += s.weight[c] * table[s.index[c] * slice_size + i];
    return v;
  }

  std::vector<float> data_, conditional_, marginal_;
  int sx_ = 0, sy_ = 0;
  std::size_t slices_ = 0;
  std::vector<std::vector<float>> params_;
};

// The format's warp of angles onto [0, 1].
double theta_to_u(double theta) { return std::sqrt(theta * (2.0 / kPi)); }
double phi_to_u(double phi) { return (phi + kPi) * (0.5 / kPi); }
// Elevation from +Z computed from the chord length, accurate near the pole.
double elevation(const Vec3& d) { return 2.0 * std::asin(std::clamp(0.5 * (d - Vec3::UnitZ()).norm(), 0.0, 1.0)); }

}  // namespace

struct RglBrdf::Data {
  std::string description;
  WarpTable ndf, sigma, vndf, rgb;
  bool jacobian = false;
};

RglBrdf RglBrdf::read(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string bytes = read_text_file(path);
  const auto fields = parse_tensor_file(bytes, where);

  auto field = [&](const std::string& name, std::uint8_t dtype, std::size_t ndim) -> const TensorField& {
    const auto it = fields.find(name);
    if (it == fields.end()) {
      if (name == "rgb" && fields.count("spectra"))
        throw Error(where + ": spectral RGL file; use the RGB variant (*_rgb.bsdf)");
      throw Error(where + ": missing field '" + name + "'");
    }
    if (it->second.dtype != dtype || it->second.shape.size() != ndim)
      throw Error(where + ": field '" + name + "' must be a " + std::to_string(ndim) + "-D " +
                  (dtype == kFloat32 ? "float32" : "uint8") + " array");
    for (std::uint64_t e : it->second.shape)
      if (e == 0) throw Error(where + ": field '" + name + "' is empty (shape " + shape_text(it->second.shape) + ")");
    return it->second;
  };
  // A field's values, all finite and of magnitude at most 1e30, so that the
  // tables' sums stay finite; `non_negative` for densities.
  auto floats = [&](const std::string& name, const TensorField& f, bool non_negative) {
    std::size_t n = 1;
    for (auto e : f.shape) n *= e;  // bounded by the file's length (parse_tensor_file)
    std::vector<float> v(n);
    std::memcpy(v.data(), bytes.data() + f.offset, n * sizeof(float));
    for (float x : v)
      if (!(std::abs(x) <= 1e30f) || (non_negative && x < 0.0f))
        throw Error(where + ": field '" + name + "' holds " + std::to_string(x) + ", expected a finite" +
                    (non_negative ? ", non-negative" : "") + " value of magnitude at most 1e30");
    return v;
  };

  const TensorField& theta_i = field("theta_i", kFloat32, 1);
  const TensorField& phi_i = field("phi_i", kFloat32, 1);
  const TensorField& ndf = field("ndf", kFloat32, 2);
  const TensorField& sigma = field("sigma", kFloat32, 2);
  const TensorField& vndf = field("vndf", kFloat32, 4);
  const TensorField& rgb = field("rgb", kFloat32, 5);
  const TensorField& jacobian = field("jacobian", kUInt8, 1);

  if (phi_i.shape[0] > 2)
    throw Error(where + ": anisotropic RGL BRDFs are not supported (phi_i has " + std::to_string(phi_i.shape[0]) +
                " samples)");
  const std::uint64_t np = phi_i.shape[0], nt = theta_i.shape[0];
  if (vndf.shape[0] != np || vndf.shape[1] != nt || rgb.shape[0] != np || rgb.shape[1] != nt || rgb.shape[2] != 3 ||
      jacobian.shape[0] != 1)
    throw Error(where + ": the shapes of 'vndf', 'rgb', 'theta_i' and 'phi_i' do not agree");
  for (const TensorField* f : {&ndf, &sigma, &vndf, &rgb})
    if (f->shape[f->shape.size() - 1] < 2 || f->shape[f->shape.size() - 2] < 2)
      throw Error(where + ": a table has fewer than 2 x 2 samples");

  const std::vector<float> theta_values = floats("theta_i", theta_i, false), phi_values = floats("phi_i", phi_i, false);
  // Interpolation divides by the steps between parameter values.
  for (const auto& [name, values] : {std::pair{"theta_i", &theta_values}, std::pair{"phi_i", &phi_values}})
    if (std::adjacent_find(values->begin(), values->end(), std::greater_equal<>()) != values->end())
      throw Error(where + ": field '" + name + "' is not strictly increasing");

  auto data = std::make_shared<Data>();
  if (const auto it = fields.find("description");
      it != fields.end() && it->second.dtype == kUInt8 && it->second.shape.size() == 1)
    data->description.assign(bytes.data() + it->second.offset, it->second.shape[0]);
  data->jacobian = bytes[jacobian.offset] != 0;
  data->ndf = WarpTable(floats("ndf", ndf, true), int(ndf.shape[1]), int(ndf.shape[0]), {}, false);
  data->sigma = WarpTable(floats("sigma", sigma, true), int(sigma.shape[1]), int(sigma.shape[0]), {}, false);
  data->vndf =
      WarpTable(floats("vndf", vndf, true), int(vndf.shape[3]), int(vndf.shape[2]), {phi_values, theta_values}, true);
  data->rgb = WarpTable(floats("rgb", rgb, false), int(rgb.shape[4]), int(rgb.shape[3]),
                        {phi_values, theta_values, {0.0f, 1.0f, 2.0f}}, false);
  return RglBrdf(std::move(data));
}

const std::string& RglBrdf::description() const { return data_->description; }

Rgb RglBrdf::eval(const Vec3& wi, const Vec3& wo) const {
  if (wi.z() <= 0.0 || wo.z() <= 0.0) return Rgb::Zero();
  const Data& d = *data_;
  const Vec3 wm = (wi + wo).normalized();
  const double theta_i = elevation(wi), phi_i = std::atan2(wi.y(), wi.x());
  const double theta_m = elevation(wm), phi_m = std::atan2(wm.y(), wm.x());
  const Eigen::Vector2d u_wi(theta_to_u(theta_i), phi_to_u(phi_i));
  // Isotropic: the micro-normal's azimuth is relative to that of wi.
  Eigen::Vector2d u_m(theta_to_u(theta_m), phi_to_u(phi_m - phi_i));
  u_m.y() -= std::floor(u_m.y());

  const std::array<double, 2> params{phi_i, theta_i};
  const Eigen::Vector2d sample = d.vndf.invert(u_m, params);
  Rgb value;
  for (int c = 0; c < 3; ++c) {
    const std::array<double, 3> p{phi_i, theta_i, double(c)};
    value[c] = d.rgb.eval(sample, p);
  }
  if (d.jacobian) value *= d.ndf.eval(u_m, {}) / (4.0 * d.sigma.eval(u_wi, {}));
  // The tables hold the BRDF times the cosine of the second direction (the
  // renderer's convention of the format's reference implementation).
  return (value / wo.z()).max(0.0);
}

}  // namespace biscale
