#include <gtest/gtest.h>

#include <limits>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/core/status.hpp"

namespace {

TEST(Finite, RejectsNanAndInf) {
  retro::Vec<double, 7> v = retro::Vec<double, 7>::Ones();
  EXPECT_TRUE(retro::all_finite(v));
  v(3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(retro::all_finite(v));
  v(3) = -std::numeric_limits<double>::infinity();
  EXPECT_FALSE(retro::all_finite(v));
  EXPECT_FALSE(retro::is_finite(std::numeric_limits<double>::infinity()));
  EXPECT_TRUE(retro::is_finite(1e308));
}

enum class DemoStatus { ok = 0, bad };

TEST(Result, OkMeansZeroStatus) {
  retro::Result<DemoStatus, double> good{DemoStatus::ok, 1.0};
  retro::Result<DemoStatus, double> bad{DemoStatus::bad, 0.0};
  EXPECT_TRUE(good.ok());
  EXPECT_FALSE(bad.ok());
}

static_assert(retro::is_fixed_dimension<7>);
static_assert(!retro::is_fixed_dimension<Eigen::Dynamic>);

}  // namespace
