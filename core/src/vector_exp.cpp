#include "biscale/core/vector_exp.hpp"

#include <cmath>

#include "biscale/core/check.hpp"

namespace biscale {

#if defined(BISCALE_HAVE_AVX2_EXP)
namespace detail {
void exp_of_scaled_avx2(const double* x, double scale, long n, double* out);  // vector_exp_avx2.cpp
}

namespace {
bool cpu_has_avx2_fma() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }
}  // namespace
#endif

void exp_of_scaled(std::span<const double> x, double scale, std::span<double> out) {
  BISCALE_CHECK_EQ(x.size(), out.size());
#if defined(BISCALE_HAVE_AVX2_EXP)
  if (cpu_has_avx2_fma()) {
    detail::exp_of_scaled_avx2(x.data(), scale, long(x.size()), out.data());
    return;
  }
#endif
  for (std::size_t k = 0; k < x.size(); ++k) out[k] = std::exp(scale * x[k]);
}

}  // namespace biscale
