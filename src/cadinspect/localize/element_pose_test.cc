// The element pose's pure parts; the fits themselves are tested on simulated scenes in
// inspect/assembly/assembly_inspection_test.cc (measured offsets, shape test).
#include "cadinspect/localize/element_pose.h"

#include <gtest/gtest.h>

namespace cadinspect {
namespace {

// Octant index bits: x > centre (1), y > centre (2), z > centre (4).
TEST(SupportOfHalfTest, PoolsTheFourOctantsOfAHalf) {
  std::array<SupportCount, 8> octants{};
  for (int cell = 0; cell < 8; ++cell) {
    octants[static_cast<std::size_t>(cell)].tested = 10 * (cell + 1);
    octants[static_cast<std::size_t>(cell)].supported = cell + 1;
    octants[static_cast<std::size_t>(cell)].chance = 0.1 * cell;
  }
  // The +z half: octants 4, 5, 6, 7.
  const SupportCount top = SupportOfHalf(octants, 2, 1);
  EXPECT_EQ(top.tested, 50 + 60 + 70 + 80);
  EXPECT_EQ(top.supported, 5 + 6 + 7 + 8);
  EXPECT_NEAR(top.chance, (50 * 0.4 + 60 * 0.5 + 70 * 0.6 + 80 * 0.7) / 260.0, 1e-12);
  // The -x half: octants 0, 2, 4, 6.
  const SupportCount left = SupportOfHalf(octants, 0, 0);
  EXPECT_EQ(left.tested, 10 + 30 + 50 + 70);
  EXPECT_EQ(left.supported, 1 + 3 + 5 + 7);
  // Two halves along one axis hold everything once.
  const SupportCount front = SupportOfHalf(octants, 1, 0), back = SupportOfHalf(octants, 1, 1);
  EXPECT_EQ(front.tested + back.tested, 360);
  // Nothing tested: chance 1 (nothing can be beyond it).
  EXPECT_EQ(SupportOfHalf(std::array<SupportCount, 8>{}, 1, 1).chance, 1.0);
}

}  // namespace
}  // namespace cadinspect
