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

}  // namespace biscale
