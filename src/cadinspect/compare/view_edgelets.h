// The edgelets of a part for one view: its static edgelets plus the silhouettes of its
// smooth surfaces seen from the camera, thinned to an image spacing. One implementation
// for the inspection (inspect/assembly) and the viewpoint planner (plan/), so that a
// view is planned with exactly the edgelets it will be inspected with.
#pragma once

#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/geometry/mesh.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

struct ViewEdgeletOptions {
  double spacing_px = 2.0;  // thin edgelets to about this image spacing (0: keep all)
  bool silhouettes = true;  // view-dependent silhouette edgelets of curved surfaces

  void Check() const;  // InputError("<options>", field, ...)
};

// Part-frame edgelets of a mesh placed by world_from_part, for a camera at cam_from_world.
// The spacing is measured at the part's bounding-box centre.
std::vector<Edgelet> SelectViewEdgelets(const EdgeletModel& model, const Mesh& mesh, const Rigid3& world_from_part,
                                        const Camera& camera, const Rigid3& cam_from_world,
                                        const ViewEdgeletOptions& options);

}  // namespace cadinspect
