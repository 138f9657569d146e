#include "biscale/core/tabulated_brdf.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "biscale/core/error.hpp"
#include "biscale/core/image_io.hpp"

namespace biscale {
namespace {

constexpr const char* kFormat = "biscale-tabulated-brdf";
constexpr int kVersion = 1;

struct Lerp1 {
  int i0, i1;
  double w1;  // weight of i1
};

// theta: cell centres at (k + 0.5) * step, clamped at both ends.
Lerp1 theta_lerp(double theta, const ThetaPhiGrid& g) {
  const double t = std::clamp(theta / g.theta_step() - 0.5, 0.0, double(g.n_theta - 1));
  const int i0 = std::min(int(t), g.n_theta - 1);
  const int i1 = std::min(i0 + 1, g.n_theta - 1);
  return {i0, i1, t - i0};
}

// phi: periodic.
Lerp1 phi_lerp(double phi, const ThetaPhiGrid& g) {
  double p = phi / g.phi_step() - 0.5;
  p -= g.n_phi * std::floor(p / g.n_phi);
  const int i0 = std::min(int(p), g.n_phi - 1);
  return {i0, (i0 + 1) % g.n_phi, p - i0};
}

std::string grid_text(const ThetaPhiGrid& g) { return std::to_string(g.n_theta) + "x" + std::to_string(g.n_phi); }

ThetaPhiGrid parse_grid(const std::string& text, const std::string& where) {
  ThetaPhiGrid g;
  if (std::sscanf(text.c_str(), "%dx%d", &g.n_theta, &g.n_phi) != 2)
    throw Error(where + ": expected 'THETAxPHI', got '" + text + "'");
  g.validate(where.c_str());
  return g;
}

}  // namespace

TabulatedBrdf::TabulatedBrdf(ThetaPhiGrid incident, ThetaPhiGrid outgoing, std::vector<Eigen::Array3f> values) {
  incident.validate("tabulated BRDF incident grid");
  outgoing.validate("tabulated BRDF outgoing grid");
  if (values.size() != std::size_t(incident.size()) * outgoing.size())
    throw Error("tabulated BRDF: expected " + std::to_string(std::size_t(incident.size()) * outgoing.size()) +
                " values, got " + std::to_string(values.size()));
  for (std::size_t k = 0; k < values.size(); ++k)
    if (!values[k].allFinite() || (values[k] < 0.0f).any())
      throw Error("tabulated BRDF: value " + std::to_string(k) + " is negative or not finite");
  table_ = std::make_shared<const Table>(Table{incident, outgoing, std::move(values)});
}

TabulatedBrdf TabulatedBrdf::bake(const std::function<Rgb(const Vec3&, const Vec3&)>& rho, ThetaPhiGrid incident,
                                  ThetaPhiGrid outgoing) {
  incident.validate("tabulated BRDF incident grid");
  outgoing.validate("tabulated BRDF outgoing grid");
  std::vector<Eigen::Array3f> values(std::size_t(incident.size()) * outgoing.size());
  for (int o = 0; o < outgoing.size(); ++o) {
    const Vec3 wo = outgoing.direction(o);
    for (int i = 0; i < incident.size(); ++i)
      values[std::size_t(o) * incident.size() + i] = rho(incident.direction(i), wo).cast<float>();
  }
  return TabulatedBrdf(incident, outgoing, std::move(values));
}

Rgb TabulatedBrdf::eval(const Vec3& wi, const Vec3& wo) const {
  if (wi.z() <= 0.0 || wo.z() <= 0.0) return Rgb::Zero();
  const Table& t = *table_;
  const Spherical si = to_spherical(wi), so = to_spherical(wo);
  const Lerp1 ti = theta_lerp(si.theta, t.incident), pi = phi_lerp(si.phi, t.incident);
  const Lerp1 to = theta_lerp(so.theta, t.outgoing), po = phi_lerp(so.phi, t.outgoing);
  const int ni = t.incident.size();
  Rgb sum = Rgb::Zero();
  for (int a = 0; a < 2; ++a) {
    const int ito = a ? to.i1 : to.i0;
    const double wa = a ? to.w1 : 1.0 - to.w1;
    for (int b = 0; b < 2; ++b) {
      const int ipo = b ? po.i1 : po.i0;
      const double wb = wa * (b ? po.w1 : 1.0 - po.w1);
      const std::size_t row = std::size_t(t.outgoing.index(ito, ipo)) * ni;
      for (int c = 0; c < 2; ++c) {
        const int iti = c ? ti.i1 : ti.i0;
        const double wc = wb * (c ? ti.w1 : 1.0 - ti.w1);
        for (int d = 0; d < 2; ++d) {
          const int ipi = d ? pi.i1 : pi.i0;
          const double wd = wc * (d ? pi.w1 : 1.0 - pi.w1);
          sum += wd * t.values[row + t.incident.index(iti, ipi)].cast<double>();
        }
      }
    }
  }
  return sum;
}

TabulatedBrdf TabulatedBrdf::read(const std::filesystem::path& path) {
  ExrAttributes attrs;
  const ImageF image = read_exr_float(path, {"R", "G", "B"}, &attrs);
  const std::string where = path.string();
  if (attrs["biscale.format"] != kFormat)
    throw Error(where + ": not a biscale tabulated BRDF (attribute biscale.format is '" + attrs["biscale.format"] +
                "', expected '" + kFormat + "')");
  if (attrs["biscale.version"] != std::to_string(kVersion))
    throw Error(where + ": tabulated BRDF version '" + attrs["biscale.version"] +
                "' is not supported; this build reads version " + std::to_string(kVersion));
  const ThetaPhiGrid gi = parse_grid(attrs["biscale.incident_grid"], where + ": biscale.incident_grid");
  const ThetaPhiGrid go = parse_grid(attrs["biscale.outgoing_grid"], where + ": biscale.outgoing_grid");
  if (image.width != gi.size() || image.height != go.size())
    throw Error(where + ": image is " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                ", expected " + std::to_string(gi.size()) + " x " + std::to_string(go.size()) + " for its grids");
  std::vector<Eigen::Array3f> values(image.data.size() / 3);
  for (std::size_t k = 0; k < values.size(); ++k)
    values[k] = {image.data[3 * k], image.data[3 * k + 1], image.data[3 * k + 2]};
  try {
    return TabulatedBrdf(gi, go, std::move(values));
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

void TabulatedBrdf::write(const std::filesystem::path& path) const {
  const Table& t = *table_;
  ImageF image(t.incident.size(), t.outgoing.size(), 3);
  for (std::size_t k = 0; k < t.values.size(); ++k)
    for (int c = 0; c < 3; ++c) image.data[3 * k + c] = t.values[k][c];
  write_exr(path, image, {"R", "G", "B"},
            {{"biscale.format", kFormat},
             {"biscale.version", std::to_string(kVersion)},
             {"biscale.incident_grid", grid_text(t.incident)},
             {"biscale.outgoing_grid", grid_text(t.outgoing)}});
}

}  // namespace biscale
