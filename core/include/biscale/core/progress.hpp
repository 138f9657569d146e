#pragma once
// How long work reports progress: the library calls back, the CLI draws.
#include <cstddef>
#include <functional>

namespace biscale {

/// Called with the units done so far and the total; must be cheap.
using ProgressCallback = std::function<void(std::size_t done, std::size_t total)>;

}  // namespace biscale
