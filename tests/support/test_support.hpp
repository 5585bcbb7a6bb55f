#pragma once
// Helpers shared by the unit tests: data location and Eigen comparisons that print both sides.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>
#include <sstream>
#include <string>

namespace stylecast::test {

/// Root of the motion data (../shared/data unless STYLECAST_DATA is set).
inline std::filesystem::path data_dir() {
  if (const char* env = std::getenv("STYLECAST_DATA")) return env;
  return STYLECAST_DATA_DIR;
}

/// Skips the calling test when a data folder is absent, saying where to get it.
#define STYLECAST_REQUIRE_DATA(sub)                                                            \
  do {                                                                                         \
    if (!std::filesystem::exists(::stylecast::test::data_dir() / (sub)))                       \
      GTEST_SKIP() << "motion data not found at " << (::stylecast::test::data_dir() / (sub))   \
                   << "; run scripts/fetch-data or set STYLECAST_DATA";                        \
  } while (0)

template <typename A, typename B>
::testing::AssertionResult eigen_near(const char* a_expr, const char* b_expr, const char*, const A& a, const B& b,
                                      double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    return ::testing::AssertionFailure() << a_expr << " and " << b_expr << " differ in shape";
  const double err = (a - b).cwiseAbs().maxCoeff();
  if (err <= tol) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os << a_expr << " vs " << b_expr << ": max |diff| " << err << " > " << tol << "\n"
     << a << "\n--- vs ---\n"
     << b;
  return ::testing::AssertionFailure() << os.str();
}

#define EXPECT_EIGEN_NEAR(a, b, tol) EXPECT_PRED_FORMAT3(::stylecast::test::eigen_near, a, b, tol)
#define ASSERT_EIGEN_NEAR(a, b, tol) ASSERT_PRED_FORMAT3(::stylecast::test::eigen_near, a, b, tol)

}  // namespace stylecast::test
