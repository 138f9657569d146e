#pragma once
// Always-on invariant checks, in the manner of pbrt's util/check.h: a failed
// check is a bug in biscale, not a user's mistake, so it throws InternalError
// (the CLI reports "internal error") with the expression, both values and
// where. BISCALE_DCHECK is the same in debug builds and nothing in release,
// for hot loops.
#include <sstream>
#include <stdexcept>
#include <string>

namespace biscale {

class InternalError : public std::logic_error {
 public:
  explicit InternalError(const std::string& message) : std::logic_error(message) {}
};

namespace detail {

[[noreturn]] inline void check_failed(const char* expression, const char* file, int line, const std::string& values) {
  throw InternalError(std::string("check failed at ") + file + ":" + std::to_string(line) + ": " + expression +
                      (values.empty() ? "" : " (" + values + ")"));
}

template <typename A, typename B>
std::string check_values(const A& a, const B& b) {
  std::ostringstream s;
  s << a << " vs " << b;
  return s.str();
}

}  // namespace detail
}  // namespace biscale

#define BISCALE_CHECK(condition) \
  ((condition) ? void(0) : ::biscale::detail::check_failed(#condition, __FILE__, __LINE__, std::string()))

#define BISCALE_CHECK_OP(op, a, b)                                                                        \
  do {                                                                                                    \
    const auto& biscale_check_a = (a);                                                                    \
    const auto& biscale_check_b = (b);                                                                    \
    if (!(biscale_check_a op biscale_check_b))                                                            \
      ::biscale::detail::check_failed(#a " " #op " " #b, __FILE__, __LINE__,                              \
                                      ::biscale::detail::check_values(biscale_check_a, biscale_check_b)); \
  } while (false)

#define BISCALE_CHECK_EQ(a, b) BISCALE_CHECK_OP(==, a, b)
#define BISCALE_CHECK_NE(a, b) BISCALE_CHECK_OP(!=, a, b)
#define BISCALE_CHECK_LT(a, b) BISCALE_CHECK_OP(<, a, b)
#define BISCALE_CHECK_LE(a, b) BISCALE_CHECK_OP(<=, a, b)
#define BISCALE_CHECK_GT(a, b) BISCALE_CHECK_OP(>, a, b)
#define BISCALE_CHECK_GE(a, b) BISCALE_CHECK_OP(>=, a, b)

#ifdef NDEBUG
#define BISCALE_DCHECK(condition) ((void)0)
#else
#define BISCALE_DCHECK(condition) BISCALE_CHECK(condition)
#endif
