#include "biscale/charts/ink_set.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "biscale/core/error.hpp"

namespace biscale::charts {

InkSet InkSet::parse(const std::string& channels_csv, int levels) {
  InkSet set;
  set.channels.clear();
  std::size_t start = 0;
  while (start <= channels_csv.size()) {
    const std::size_t end = std::min(channels_csv.find(',', start), channels_csv.size());
    set.channels.push_back(channels_csv.substr(start, end - start));
    start = end + 1;
  }
  set.levels = levels;
  set.validate();
  return set;
}

std::uint8_t InkSet::level_value(int level) const {
  return static_cast<std::uint8_t>(std::lround(255.0 * level / (levels - 1)));
}

std::size_t InkSet::combination_count() const {
  std::size_t n = 1;
  for (std::size_t c = 0; c < channels.size(); ++c) n *= std::size_t(levels);
  return n;
}

std::vector<int> InkSet::combination(std::size_t index) const {
  std::vector<int> levels_of(channels.size());
  for (std::size_t c = channels.size(); c-- > 0;) {
    levels_of[c] = int(index % levels);
    index /= levels;
  }
  return levels_of;
}

void InkSet::validate() const {
  if (channels.empty() || channels.size() > 16)
    throw Error("ink set: expected 1 to 16 ink channels, got " + std::to_string(channels.size()));
  std::set<std::string> seen;
  for (const auto& c : channels) {
    if (c.empty() || c.find_first_of(" \t\n,\"") != std::string::npos)
      throw Error("ink set: channel name '" + c + "' must be non-empty, without spaces, commas or quotes");
    if (!seen.insert(c).second) throw Error("ink set: channel '" + c + "' appears twice");
  }
  if (levels < 2 || levels > 256)
    throw Error("ink set: " + std::to_string(levels) + " levels per channel; expected 2 to 256");
  // Guard the product before anyone allocates for it.
  double n = std::pow(double(levels), double(channels.size()));
  if (n > 1e7)
    throw Error("ink set: " + std::to_string(levels) + " levels of " + std::to_string(channels.size()) +
                " channels make " + std::to_string(std::llround(n)) + " combinations; at most 10,000,000 fit a chart");
}

}  // namespace biscale::charts
