// The allocation counter must catch real allocations (else every "no allocation" test is worthless)
// and stay silent on fixed-size Eigen work (else it would be unusable on the core).
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "retro_test/allocation_counter.hpp"

namespace {

TEST(AllocationCounter, IsActive) { EXPECT_TRUE(retro::test::allocation_counter_active()); }

TEST(AllocationCounter, CatchesOperatorNew) {
  retro::test::AllocationScope scope;
  auto p = std::make_unique<double[]>(100);
  p[3] = 1.0;
  EXPECT_GE(scope.allocations(), 1u);
  EXPECT_GE(scope.bytes(), 100 * sizeof(double));
}

TEST(AllocationCounter, CatchesVectorGrowthAndFree) {
  retro::test::AllocationScope scope;
  {
    std::vector<int> v;
    for (int i = 0; i < 1000; ++i) v.push_back(i);
    EXPECT_EQ(v[999], 999);
  }
  EXPECT_GE(scope.allocations(), 2u);
  EXPECT_EQ(scope.allocations(), scope.deallocations());
}

TEST(AllocationCounter, CatchesCMallocAndDynamicEigen) {
  retro::test::AllocationScope scope;
  void* volatile raw = std::malloc(64);
  std::free(raw);
  Eigen::MatrixXd dynamic = Eigen::MatrixXd::Random(20, 20);
  EXPECT_GT(dynamic.norm(), 0.0);
  EXPECT_GE(scope.allocations(), 2u);
}

TEST(AllocationCounter, CatchesStringInsideMacroScope) {
  // The macro must fail on a real allocation: check the underlying scope directly.
  retro::test::AllocationScope scope;
  std::string s(200, 'x');
  EXPECT_EQ(s.size(), 200u);
  EXPECT_GE(scope.allocations(), 1u);
}

TEST(AllocationCounter, SilentOnFixedSizeEigen) {
  Eigen::Matrix<double, 14, 14> a = Eigen::Matrix<double, 14, 14>::Random();
  Eigen::Matrix<double, 14, 14> spd = a * a.transpose() + 14.0 * Eigen::Matrix<double, 14, 14>::Identity();
  Eigen::Matrix<double, 14, 1> b = Eigen::Matrix<double, 14, 1>::Ones();
  Eigen::Matrix<double, 14, 1> x;
  RETRO_EXPECT_NO_ALLOCATION({
    Eigen::LLT<Eigen::Matrix<double, 14, 14>> llt(spd);
    x = llt.solve(b);
    a.noalias() = spd.lazyProduct(a);
  });
  EXPECT_LT((spd * x - b).norm(), 1e-10);
}

TEST(AllocationCounter, ThreadLocalCountsAreMonotone) {
  const auto before = retro::test::thread_allocation_totals();
  // Direct calls of the replaceable functions: unlike a new-expression, the compiler may not elide them.
  void* p = ::operator new(sizeof(int));
  ::operator delete(p);
  const auto after = retro::test::thread_allocation_totals();
  EXPECT_EQ(after.allocations, before.allocations + 1);
  EXPECT_EQ(after.deallocations, before.deallocations + 1);
}

}  // namespace
