// Closed, outward-oriented primitive meshes in their own frame, for procedural models
// and analytic test scenes.
#pragma once

#include <Eigen/Core>

#include <vector>

#include "cadinspect/geometry/mesh.h"

namespace cadinspect {

// Axis-aligned box with one corner at min_corner and the opposite at min_corner + size.
Mesh MakeBox(const Eigen::Vector3d& size, const Eigen::Vector3d& min_corner);
// Box centred on the origin.
Mesh MakeCenteredBox(const Eigen::Vector3d& size);
// Cylinder about +z from z = z0 to z = z0 + height, with `segments` facets (>= 3).
Mesh MakeCylinder(double radius, double height, int segments, double z0 = 0.0);
// Tube (cylinder with a coaxial hole) about +z from 0 to height.
Mesh MakeTube(double outer_radius, double inner_radius, double height, int segments);
// Sphere from a subdivided icosahedron (20 * 4^subdivisions triangles), centred on the
// origin; its vertices lie exactly on the sphere.
Mesh MakeIcosphere(double radius, int subdivisions);
// A simple polygon (counter-clockwise in the x-y plane, no self-intersection, may be
// concave) extruded along +z from 0 to height. Caps by ear clipping.
Mesh MakePrism(const std::vector<Eigen::Vector2d>& polygon, double height);
// A regular polygon of n corners with circumradius r, first corner on +x.
std::vector<Eigen::Vector2d> RegularPolygon(int corners, double radius);
// Triangulates a simple CCW polygon (ear clipping); indices into polygon.
std::vector<Triangle> TriangulatePolygon(const std::vector<Eigen::Vector2d>& polygon);

}  // namespace cadinspect
