#pragma once
// The printer's ink channels and the levels at which the chart samples them
// (paper Sec. 5, "BRDF Gamut Measurement": 8 levels of R, G, B and white).
#include <cstdint>
#include <string>
#include <vector>

namespace biscale::charts {

struct InkSet {
  std::vector<std::string> channels{"R", "G", "B", "W"};
  int levels = 8;

  /// "R,G,B,W" (or "C,M,Y,K,W", ...) with `levels` levels per channel.
  static InkSet parse(const std::string& channels_csv, int levels);

  /// 8-bit coverage of level l of `levels`: round(255 l / (levels - 1)).
  std::uint8_t level_value(int level) const;
  /// levels ^ channels.
  std::size_t combination_count() const;
  /// The levels of combination `index`, first channel varying slowest.
  std::vector<int> combination(std::size_t index) const;

  /// Throws biscale::Error unless there are 1..16 distinct, non-empty channel
  /// names and 2..256 levels.
  void validate() const;
  bool operator==(const InkSet&) const = default;
};

}  // namespace biscale::charts
