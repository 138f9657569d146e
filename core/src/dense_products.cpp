#include "biscale/core/dense_products.hpp"

#include <blis.h>

#include <cstdlib>
#include <string>

#include "biscale/core/check.hpp"

namespace biscale {
namespace {

// BLIS picks its kernels once, at its first call, by the CPU's model, and a
// model newer than the library gets its reference kernels, which do not
// vectorise. So before that first call (at load time), unless the user chose
// one (BLIS_ARCH_TYPE), ask for the kernel set of the widest instructions the
// CPU runs. Results then depend on the CPU's instructions, as they did on its
// model, and never on the thread count.
[[maybe_unused]] const bool kKernelsChosen = [] {
  if (std::getenv("BLIS_ARCH_TYPE")) return false;
#if defined(__x86_64__)
  __builtin_cpu_init();  // this runs among the constructors, maybe before GCC's own
  const bool avx2 = __builtin_cpu_supports("avx") && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  const bool avx512 = avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                      __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
  int arch = -1;
#if defined(BLIS_CONFIG_SKX)
  if (avx512) arch = int(BLIS_ARCH_SKX);
#endif
#if defined(BLIS_CONFIG_HASWELL)
  if (arch < 0 && avx2) arch = int(BLIS_ARCH_HASWELL);
#endif
  if (arch >= 0) return setenv("BLIS_ARCH_TYPE", std::to_string(arch).c_str(), 0) == 0;
#endif
  return false;
}();

// BLIS takes non-const operands; it only reads the inputs.
template <typename Dense>
double* operand(const Eigen::Ref<const Dense>& m) {
  return const_cast<double*>(m.data());
}

// One thread for this call, whatever the library was built with or the
// environment (BLIS_NUM_THREADS) asks for.
rntm_t one_thread() {
  rntm_t rntm = BLIS_RNTM_INITIALIZER;
  bli_rntm_set_num_threads(1, &rntm);
  return rntm;
}

}  // namespace

void add_gram_lower(const Eigen::Ref<const Eigen::MatrixXd>& a, Eigen::Ref<Eigen::MatrixXd> gram) {
  BISCALE_CHECK_EQ(gram.rows(), a.cols());
  BISCALE_CHECK_EQ(gram.cols(), a.cols());
  if (a.rows() == 0 || a.cols() == 0) return;
  double one = 1.0;
  rntm_t rntm = one_thread();
  bli_dsyrk_ex(BLIS_LOWER, BLIS_TRANSPOSE, gram.rows(), a.rows(), &one, operand<Eigen::MatrixXd>(a), 1, a.outerStride(),
               &one, gram.data(), 1, gram.outerStride(), nullptr, &rntm);
}

void add_transposed_product(const Eigen::Ref<const Eigen::MatrixXd>& a, const Eigen::Ref<const Eigen::MatrixXd>& b,
                            Eigen::Ref<Eigen::MatrixXd> c) {
  BISCALE_CHECK_EQ(a.rows(), b.rows());
  BISCALE_CHECK_EQ(c.rows(), a.cols());
  BISCALE_CHECK_EQ(c.cols(), b.cols());
  if (a.rows() == 0 || c.size() == 0) return;
  double one = 1.0;
  rntm_t rntm = one_thread();
  bli_dgemm_ex(BLIS_TRANSPOSE, BLIS_NO_TRANSPOSE, c.rows(), c.cols(), a.rows(), &one, operand<Eigen::MatrixXd>(a), 1,
               a.outerStride(), operand<Eigen::MatrixXd>(b), 1, b.outerStride(), &one, c.data(), 1, c.outerStride(),
               nullptr, &rntm);
}

std::string dense_kernels() {
  bli_init();  // idempotent; the kernel set is known once BLIS has started
  return bli_arch_string(bli_arch_query_id());
}

void multiply(const Eigen::Ref<const Eigen::MatrixXd>& a, const Eigen::Ref<const Eigen::VectorXd>& x,
              Eigen::Ref<Eigen::VectorXd> y) {
  BISCALE_CHECK_EQ(x.size(), a.cols());
  BISCALE_CHECK_EQ(y.size(), a.rows());
  if (a.rows() == 0) return;
  if (a.cols() == 0) {
    y.setZero();
    return;
  }
  double one = 1.0, zero = 0.0;
  rntm_t rntm = one_thread();
  bli_dgemv_ex(BLIS_NO_TRANSPOSE, BLIS_NO_CONJUGATE, a.rows(), a.cols(), &one, operand<Eigen::MatrixXd>(a), 1,
               a.outerStride(), operand<Eigen::VectorXd>(x), x.innerStride(), &zero, y.data(), y.innerStride(), nullptr,
               &rntm);
}

}  // namespace biscale
