#include "biscale/core/angular_domain.hpp"

#include <cmath>
#include <string>

#include "biscale/core/error.hpp"

namespace biscale {

double ThetaPhiGrid::solid_angle(int it) const {
  const double t0 = it * theta_step();
  const double t1 = (it + 1) * theta_step();
  return (std::cos(t0) - std::cos(t1)) * phi_step();
}

void ThetaPhiGrid::validate(const char* what) const {
  constexpr int kMax = 4096;
  if (n_theta < 1 || n_phi < 1 || n_theta > kMax || n_phi > kMax)
    throw Error(std::string(what) + ": angular grid " + std::to_string(n_theta) + " x " + std::to_string(n_phi) +
                " is invalid; expected 1.." + std::to_string(kMax) + " theta and phi samples");
}

DirectionSet DirectionSet::from_grid(const ThetaPhiGrid& grid) {
  grid.validate("direction set");
  DirectionSet set;
  set.directions.reserve(grid.size());
  set.weights.reserve(grid.size());
  for (int k = 0; k < grid.size(); ++k) {
    set.directions.push_back(grid.direction(k));
    set.weights.push_back(grid.solid_angle(k / grid.n_phi));
  }
  return set;
}

AngularDomain AngularDomain::from_grid(const ThetaPhiGrid& grid) {
  DirectionSet set = DirectionSet::from_grid(grid);
  return {set, set};
}

AngularDomain AngularDomain::isotropic_reduction(const ThetaPhiGrid& grid) {
  grid.validate("isotropic domain");
  AngularDomain d;
  for (int it = 0; it < grid.n_theta; ++it) {
    d.incident.directions.push_back(from_spherical(grid.theta(it), grid.phi(0)));
    d.incident.weights.push_back(grid.n_phi * grid.solid_angle(it));
  }
  // Outgoing phi_o = phi_i + k step; k and n_phi - k see the same BRDF values.
  for (int it = 0; it < grid.n_theta; ++it)
    for (int k = 0; 2 * k <= grid.n_phi; ++k) {
      const bool self_mirrored = k == 0 || 2 * k == grid.n_phi;
      d.outgoing.directions.push_back(from_spherical(grid.theta(it), grid.phi(k)));
      d.outgoing.weights.push_back((self_mirrored ? 1.0 : 2.0) * grid.solid_angle(it));
    }
  return d;
}

}  // namespace biscale
