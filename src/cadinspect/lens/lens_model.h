// A procedural freeform headlamp cover lens: the CAD the lens inspection plans and
// simulates with (paper 004, issue 8). Real lenses come as meshes (STL/OBJ) with a zone
// map; this one is generated so that tests and the simulated station have a lens with
// known geometry and zones.
//
// The outer face is a parametric patch over (u, v) in [-1, 1]^2 in the lens frame (x
// along the lens, y across, z out of the outer face towards the cameras):
//   x = L/2 u
//   y = W/2 v (1 - taper u^6)                          (the ends narrow)
//   z = crown (1 - v^2) + bulge (1 - u^2) - sweep max(0, u)^3
// so it is doubly curved, and its +x end wraps back like a lens that turns round the
// car's corner (normals there turn up to tens of degrees from z).
// Zones (the guideline's sketch, figure 3): red inside the ellipse (u/ru)^2 + (v/rv)^2
// <= 1 (where the light leaves the lamp), yellow inside the ellipse of yellow_scale
// times those semi-axes, green at the rim.
// The mesh is a grid of grid_mm spacing (two triangles per cell, outer normals +z-ish);
// the planning elements are cells of about element_mm, each the union of its grid
// cells, with its area-weighted centre and normal and the zone of its centre.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "cadinspect/geometry/mesh.h"
#include "cadinspect/inspect/lens/sensor_planning.h"

namespace cadinspect {

struct LensModelOptions {
  double length_mm = 320;   // L
  double width_mm = 150;    // W
  double taper = 0.25;
  double crown_mm = 18;     // curvature across
  double bulge_mm = 22;     // curvature along
  double sweep_mm = 70;     // the wrap at the +x end
  double red_u = 0.45, red_v = 0.5;  // red ellipse semi-axes in (u, v)
  double yellow_scale = 1.6;         // the yellow ellipse's semi-axes / the red one's
  double grid_mm = 2.0;     // mesh spacing (about; a whole number of cells along u, v)
  double element_mm = 8.0;  // planning element size (a whole number of grid cells)

  void Check() const;  // InputError("<lens model>", field, ...)
};

struct LensModel {
  LensModelOptions options;
  std::shared_ptr<const Mesh> mesh;     // the outer face, lens frame
  std::vector<LensElement> elements;    // planning elements
  std::vector<int> element_of_triangle; // per mesh triangle, its element
  std::vector<Eigen::Vector2d> element_uv;  // (u, v) of each element's centre cell
  int elements_u = 0, elements_v = 0;       // element e = ej * elements_u + ei

  // The surface, its unit outer normal and the zone at (u, v) in [-1, 1]^2.
  Eigen::Vector3d Point(double u, double v) const;
  Eigen::Vector3d Normal(double u, double v) const;
  LensZone ZoneAt(double u, double v) const;
  // The element holding (u, v) (clamped to the patch), and its zone: the CAD's zone
  // map, which is what inspection sees (ZoneAt is the sketch it was drawn from).
  int ElementAt(double u, double v) const;
  LensZone ElementZoneAt(double u, double v) const { return elements[ElementAt(u, v)].zone; }
};

LensModel MakeFreeformLens(const LensModelOptions& options = {});

}  // namespace cadinspect
