// libFuzzer entry point: ReadMeshFromMemory on arbitrary bytes as OBJ. Bad input must
// end in cadinspect::InputError; any other exception or a crash is a finding.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const auto mesh = cadinspect::ReadMeshFromMemory(bytes, "obj", "fuzz.obj");
    // Touch the derived data so that inconsistencies show up under the sanitizers.
    volatile double sink = mesh->area() + mesh->SignedVolume() +
                           static_cast<double>(mesh->CountBoundaryEdges());
    (void)sink;
  } catch (const cadinspect::InputError&) {
  }
  return 0;
}
