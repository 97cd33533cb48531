#include "cadinspect/util/memory.h"

#include <gtest/gtest.h>

#if defined(__GLIBC__)
#include <malloc.h>

#include <cstdlib>
#include <cstring>
#endif

namespace cadinspect {
namespace {

#if defined(__GLIBC__)
// After the setting, an 8 MB block (one 1920x1080 float image) freed stays in the heap:
// the memory glibc holds for reuse grows by at least its size instead of going back.
TEST(MemoryTest, FreedImageSizedBlocksStayForReuse) {
  ASSERT_TRUE(KeepLargeBlocksForReuse());
  constexpr std::size_t kBytes = 1920 * 1080 * sizeof(float);
  const std::size_t before = mallinfo2().fordblks, mapped_before = mallinfo2().hblkhd;
  void* block = std::malloc(kBytes);
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, kBytes);
  EXPECT_EQ(mallinfo2().hblkhd, mapped_before) << "the block was mmapped, not taken from the heap";
  std::free(block);
  EXPECT_GE(mallinfo2().fordblks, before + kBytes) << "the freed block went back to the system";
}
#endif

}  // namespace
}  // namespace cadinspect
