// Compiled with -mavx2 -mfma and called only where the CPU has both (see
// vector_exp.cpp). It includes nothing but the intrinsics, whose functions
// are always inlined: an inline function of another header compiled here
// could be the one copy the linker keeps for the whole program, and run AVX2
// instructions on a CPU without them.
#include <immintrin.h>

// glibc's AVX2 exp of four doubles (libmvec, the x86-64 vector function ABI).
extern "C" __m256d _ZGVdN4v_exp(__m256d);

namespace biscale::detail {

void exp_of_scaled_avx2(const double* x, double scale, long n, double* out) {
  const __m256d s = _mm256_set1_pd(scale);
  long k = 0;
  for (; k + 4 <= n; k += 4) _mm256_storeu_pd(out + k, _ZGVdN4v_exp(_mm256_mul_pd(_mm256_loadu_pd(x + k), s)));
  if (k == n) return;
  // The last one to three values through the same kernel, so that a value's
  // exp does not depend on its position in the array.
  alignas(32) double in[4] = {0.0, 0.0, 0.0, 0.0}, result[4];
  for (long r = k; r < n; ++r) in[r - k] = x[r];
  _mm256_store_pd(result, _ZGVdN4v_exp(_mm256_mul_pd(_mm256_load_pd(in), s)));
  for (long r = k; r < n; ++r) out[r] = result[r - k];
}

}  // namespace biscale::detail
