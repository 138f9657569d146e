#include "biscale/core/dense_products.hpp"

#include <blis.h>

#include "biscale/core/check.hpp"

namespace biscale {
namespace {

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
