// Parallel settings. Work is split with oneTBB; results never depend on the thread
// count (fixed-order reductions), only the speed does.
#pragma once

#include <memory>

namespace cadinspect {

// Limits oneTBB to `threads` workers while the returned object lives (0: all cores).
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cadinspect
