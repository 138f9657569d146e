#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "biscale/core/check.hpp"
#include "biscale/core/dense_products.hpp"

namespace biscale {
namespace {

// Blocks of a larger matrix (an outer stride other than the rows), as the
// normal equations pass them, against Eigen's own products summed term by term.
TEST(DenseProducts, MatchTheirDefinitionOnBlocks) {
  Eigen::MatrixXd big = Eigen::MatrixXd::Random(517, 70), other = Eigen::MatrixXd::Random(517, 9);
  const auto a = big.block(3, 5, 500, 61);
  const auto b = other.block(3, 1, 500, 7);
  Eigen::MatrixXd gram = Eigen::MatrixXd::Constant(61, 61, 2.0);
  add_gram_lower(a, gram);
  Eigen::MatrixXd want(61, 61);
  for (Eigen::Index i = 0; i < 61; ++i)
    for (Eigen::Index j = 0; j < 61; ++j) want(i, j) = 2.0 + a.col(i).dot(a.col(j));
  for (Eigen::Index j = 0; j < 61; ++j)
    for (Eigen::Index i = 0; i < 61; ++i) {
      if (i >= j)
        EXPECT_NEAR(gram(i, j), want(i, j), 1e-12 * want.cwiseAbs().maxCoeff()) << i << ", " << j;
      else
        EXPECT_EQ(gram(i, j), 2.0) << "the upper triangle is left as it was: " << i << ", " << j;
    }
  Eigen::MatrixXd c = Eigen::MatrixXd::Ones(70, 9);
  add_transposed_product(a, b, c.block(2, 1, 61, 7));
  const Eigen::MatrixXd c_want = Eigen::MatrixXd::Ones(61, 7) + a.transpose() * b;
  EXPECT_LT((c.block(2, 1, 61, 7) - c_want).cwiseAbs().maxCoeff(), 1e-12 * c_want.cwiseAbs().maxCoeff());
  EXPECT_EQ(c(0, 0), 1.0);  // outside the block
  Eigen::VectorXd x = Eigen::VectorXd::Random(80), y = Eigen::VectorXd::Constant(530, 5.0);
  multiply(a, x.segment(4, 61), y.segment(7, 500));
  Eigen::VectorXd y_want(500);
  for (Eigen::Index i = 0; i < 500; ++i) y_want[i] = a.row(i).dot(x.segment(4, 61));
  EXPECT_LT((y.segment(7, 500) - y_want).cwiseAbs().maxCoeff(), 1e-12 * y_want.cwiseAbs().maxCoeff());
  EXPECT_EQ(y[6], 5.0);  // outside the segment
  EXPECT_EQ(y[507], 5.0);
  // No rows: nothing added.
  Eigen::MatrixXd none = Eigen::MatrixXd::Constant(4, 4, 3.0);
  add_gram_lower(Eigen::MatrixXd(0, 4), none);
  EXPECT_EQ(none, Eigen::MatrixXd::Constant(4, 4, 3.0));
}

// The same bits whichever thread computes them and wherever the operands lie
// in memory (BLIS's kernels may start at an aligned boundary): the mapping's results must not depend on its thread
// count.
TEST(DenseProducts, TheSameBitsOnAnyThreadAndAlignment) {
  const Eigen::MatrixXd a = Eigen::MatrixXd::Random(1031, 97);
  Eigen::MatrixXd ref = Eigen::MatrixXd::Zero(97, 97);
  add_gram_lower(a, ref);
  const Eigen::MatrixXd square = a.topRows(97);
  const Eigen::VectorXd x = Eigen::VectorXd::Random(97);
  Eigen::VectorXd y_ref(97);
  multiply(square, x, y_ref);
  std::vector<int> differ(16, 0), differ_y(16, 0);
  tbb::parallel_for(0, 16, [&](int k) {
    // Copies offset by k doubles inside larger buffers.
    std::vector<double> buffer(std::size_t(a.size() + 16));
    Eigen::Map<Eigen::MatrixXd> copy(buffer.data() + k, a.rows(), a.cols());
    copy = a;
    Eigen::MatrixXd g = Eigen::MatrixXd::Zero(97, 97);
    add_gram_lower(copy, g);
    differ[std::size_t(k)] = std::memcmp(g.data(), ref.data(), sizeof(double) * std::size_t(g.size())) != 0;
    std::vector<double> vectors(std::size_t(3 * 97 + 16));
    Eigen::Map<Eigen::MatrixXd> square_copy(buffer.data() + k, 97, 97);
    square_copy = square;
    Eigen::Map<Eigen::VectorXd> x_copy(vectors.data() + k, 97), y(vectors.data() + 97 + 2 * k, 97);
    x_copy = x;
    multiply(square_copy, x_copy, y);
    differ_y[std::size_t(k)] = std::memcmp(y.data(), y_ref.data(), sizeof(double) * 97) != 0;
  });
  for (int k = 0; k < 16; ++k) {
    EXPECT_EQ(differ[std::size_t(k)], 0) << "offset " << k;
    EXPECT_EQ(differ_y[std::size_t(k)], 0) << "offset " << k;
  }
}

// BLIS's reference kernels do not vectorise. A CPU with AVX2 and FMA runs
// vector kernels, whatever its model (BLIS 0.9 does not know the newest).
TEST(DenseProducts, VectorKernelsWhereTheCpuHasThem) {
  const std::string kernels = dense_kernels();
  std::printf("BLIS kernels: %s\n", kernels.c_str());
#if defined(__x86_64__)
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    EXPECT_NE(kernels, "generic");
  }
#endif
}

TEST(DenseProducts, MismatchedShapesAreABug) {
  Eigen::MatrixXd g(3, 3);
  EXPECT_THROW(add_gram_lower(Eigen::MatrixXd::Zero(5, 4), g), InternalError);
  Eigen::MatrixXd c(4, 2);
  EXPECT_THROW(add_transposed_product(Eigen::MatrixXd::Zero(5, 4), Eigen::MatrixXd::Zero(6, 2), c), InternalError);
  Eigen::VectorXd y(5);
  EXPECT_THROW(multiply(Eigen::MatrixXd::Zero(5, 4), Eigen::VectorXd::Zero(3), y), InternalError);
  EXPECT_THROW(multiply(Eigen::MatrixXd::Zero(4, 4), Eigen::VectorXd::Zero(4), y), InternalError);
}

}  // namespace
}  // namespace biscale
