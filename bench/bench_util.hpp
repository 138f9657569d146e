#pragma once
// What the benchmark programs share.
#include <chrono>

namespace biscale::bench {

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace biscale::bench
