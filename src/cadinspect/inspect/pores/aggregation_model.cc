// The MeshScreenModel overload, in its own object file so that users of the rest of
// aggregation.cc need not link the mesh-screen generator.
#include "cadinspect/inspect/pores/aggregation.h"
#include "cadinspect/sim/mesh_screens.h"

namespace cadinspect {

std::vector<ReferencePoreLocation> LocateReferencePores(const PoreExtractionResult& reference,
                                                        const RenderBuffers& buffers, const Camera& camera,
                                                        const Rigid3& cam_from_world, const MeshScreenModel& model,
                                                        const PoreLocationOptions& options) {
  return LocateReferencePores(reference, buffers, camera, cam_from_world,
                              [&model](int part, int triangle) { return model.PoreOfTriangle(part, triangle); }, options);
}

}  // namespace cadinspect
