// Checks for programming errors (a caller's bug). A failed check throws
// cadinspect::InternalError with the file and line, so that tests can assert it and
// the CLI can report it without aborting. Bad user input is not a failed check: it is
// an InputError (error.h).
#pragma once

#include <sstream>
#include <string>

#include "cadinspect/util/error.h"

namespace cadinspect::internal {

// Collects a streamed message and throws when it goes out of scope.
class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition) {
    stream_ << file << ":" << line << ": check failed: " << condition << " ";
  }
  [[noreturn]] ~CheckFailure() noexcept(false) { throw InternalError(stream_.str()); }
  std::ostream& stream() { return stream_; }

 private:
  std::ostringstream stream_;
};

}  // namespace cadinspect::internal

// CADINSPECT_CHECK(cond) << "extra context";
#define CADINSPECT_CHECK(condition) \
  if (condition) {                  \
  } else                            \
    ::cadinspect::internal::CheckFailure(__FILE__, __LINE__, #condition).stream()

#define CADINSPECT_CHECK_EQ(a, b) CADINSPECT_CHECK((a) == (b)) << (a) << " vs " << (b) << " "
#define CADINSPECT_CHECK_GT(a, b) CADINSPECT_CHECK((a) > (b)) << (a) << " vs " << (b) << " "
#define CADINSPECT_CHECK_GE(a, b) CADINSPECT_CHECK((a) >= (b)) << (a) << " vs " << (b) << " "
#define CADINSPECT_CHECK_LT(a, b) CADINSPECT_CHECK((a) < (b)) << (a) << " vs " << (b) << " "
