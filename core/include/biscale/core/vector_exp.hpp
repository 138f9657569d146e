#pragma once
// exp over an array, the inner loop of every Beckmann lobe that mapping
// evaluates. biscale is built for any x86-64, where a compiler's exp (and
// Eigen's) handles two doubles at a time at best; on a CPU with AVX2 and FMA
// this runs glibc's vector exp (libmvec) four at a time instead.
#include <span>

namespace biscale {

/// out[k] = exp(scale x[k]). x and out must have the same size (they may be
/// the same array). Which kernel runs depends on the CPU alone, so results
/// are the same on any thread count; the two kernels may differ in the last
/// bit, as any two exp implementations may.
void exp_of_scaled(std::span<const double> x, double scale, std::span<double> out);

}  // namespace biscale
