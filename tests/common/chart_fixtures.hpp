#pragma once
// What the chart tests share: the paper's chart with a few control tiles.
#include "biscale/charts/ink_chart.hpp"

namespace biscale::test {

inline charts::InkChartOptions paper_options(bool randomize) {
  charts::InkChartOptions o;
  o.randomize = randomize;
  o.seed = 42;
  o.controls = {{"base", {0, 0, 0, 0}, 4}, {"white", {0, 0, 0, 7}, 3}};
  return o;
}

}  // namespace biscale::test
