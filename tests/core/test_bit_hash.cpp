#include <gtest/gtest.h>

#include <cstring>

#include <Eigen/Core>

#include "retro_test/bit_hash.hpp"

namespace {

TEST(BitHash, KnownFnv1aVector) {
  // FNV-1a 64 of "a" is 0xaf63dc4c8601ec8c (published test vector).
  EXPECT_EQ(retro::test::hash_bytes("a", 1), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(retro::test::hash_bytes("", 0), 0xcbf29ce484222325ull);
}

TEST(BitHash, DistinguishesSignedZeroAndLastBit) {
  retro::test::BitHash a, b, c;
  a.add(0.0);
  b.add(-0.0);
  c.add(std::nextafter(0.0, 1.0));
  EXPECT_NE(a.value(), b.value());
  EXPECT_NE(a.value(), c.value());
}

TEST(BitHash, EigenOrderIsColumnMajorAndLayoutIndependent) {
  Eigen::Matrix<double, 2, 3> m;
  m << 1, 2, 3, 4, 5, 6;
  Eigen::Matrix<double, 2, 3, Eigen::RowMajor> r = m;
  retro::test::BitHash hm, hr;
  hm.add(m);
  hr.add(r);
  EXPECT_EQ(hm.value(), hr.value());
  retro::test::BitHash manual;
  for (double v : {1.0, 4.0, 2.0, 5.0, 3.0, 6.0}) manual.add(v);
  EXPECT_EQ(manual.value(), hm.value());
}

}  // namespace
