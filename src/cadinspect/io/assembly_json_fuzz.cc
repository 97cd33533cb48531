// libFuzzer entry point: assembly.json parsing and validation. Only InputError may come
// out; any other exception, crash or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "cadinspect/io/assembly_json.h"
#include "cadinspect/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cadinspect::AssemblyFile file =
        cadinspect::ParseAssemblyFile(cadinspect::JsonNode::Parse(text, "assembly.json"));
    (void)file;
  } catch (const cadinspect::InputError&) {
  }
  return 0;
}
