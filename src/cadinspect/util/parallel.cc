#include "cadinspect/util/parallel.h"

#include <tbb/global_control.h>

#include "cadinspect/util/check.h"

namespace cadinspect {

struct ThreadLimit::Impl {
  std::unique_ptr<tbb::global_control> control;
};

ThreadLimit::ThreadLimit(int threads) : impl_(std::make_unique<Impl>()) {
  CADINSPECT_CHECK_GE(threads, 0);
  if (threads > 0) {
    impl_->control = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  }
}

ThreadLimit::~ThreadLimit() = default;

}  // namespace cadinspect
