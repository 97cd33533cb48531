// libFuzzer entry point: truth.json parsing and validation.
#include <cstddef>
#include <cstdint>
#include <string>

#include "cadinspect/io/truth_json.h"
#include "cadinspect/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cadinspect::Truth truth = cadinspect::ParseTruth(cadinspect::JsonNode::Parse(text, "truth.json"));
    (void)cadinspect::TruthToJson(truth).dump();
  } catch (const cadinspect::InputError&) {
  }
  return 0;
}
