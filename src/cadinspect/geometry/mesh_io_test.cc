#include "cadinspect/geometry/mesh_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

namespace fs = std::filesystem;
using cadinspect::testing::SharedData;
using cadinspect::testing::TempDir;

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// The unit box corners and quads of MakeBox, written out by hand for ASCII formats.
Mesh ReferenceBox() { return MakeBox({10, 20, 30}, {1, 2, 3}); }

std::string AsciiStl(const Mesh& mesh) {
  std::ostringstream s;
  s.precision(9);
  s << "solid box\n";
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i) {
    const auto& n = mesh.face_normals()[i];
    s << "  facet normal " << n.x() << " " << n.y() << " " << n.z() << "\n    outer loop\n";
    for (auto index : mesh.triangles()[i]) {
      const auto& v = mesh.vertices()[index];
      s << "      vertex " << v.x() << " " << v.y() << " " << v.z() << "\n";
    }
    s << "    endloop\n  endfacet\n";
  }
  s << "endsolid box\n";
  return s.str();
}

std::string Obj(const Mesh& mesh) {
  std::ostringstream s;
  s.precision(9);
  s << "# box\no box\n";
  for (const auto& v : mesh.vertices()) s << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
  for (const auto& t : mesh.triangles())
    s << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  return s.str();
}

std::string AsciiPly(const Mesh& mesh) {
  std::ostringstream s;
  s.precision(9);
  s << "ply\nformat ascii 1.0\nelement vertex " << mesh.vertex_count()
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face "
    << mesh.triangle_count() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : mesh.vertices()) s << v.x() << " " << v.y() << " " << v.z() << "\n";
  for (const auto& t : mesh.triangles()) s << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return s.str();
}

void ExpectSameBox(const Mesh& read, const Mesh& reference) {
  EXPECT_EQ(read.vertex_count(), reference.vertex_count());
  EXPECT_EQ(read.triangle_count(), reference.triangle_count());
  EXPECT_NEAR(read.area(), reference.area(), 1e-6 * reference.area());
  EXPECT_NEAR(read.SignedVolume(), reference.SignedVolume(), 1e-6 * reference.SignedVolume());
  EXPECT_TRUE(read.bounding_box().min().isApprox(reference.bounding_box().min(), 1e-9));
  EXPECT_TRUE(read.bounding_box().max().isApprox(reference.bounding_box().max(), 1e-9));
  EXPECT_EQ(read.CountBoundaryEdges(), 0u);
}

// Expects an InputError whose message names the file.
template <typename F>
void ExpectInputErrorNaming(F&& read, const std::string& file_name) {
  try {
    read();
    ADD_FAILURE() << "expected an InputError naming " << file_name;
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(file_name), std::string::npos) << error.what();
  }
}

TEST(MeshIo, BinaryStlRoundTrip) {
  TempDir dir;
  const Mesh box = ReferenceBox();
  const fs::path path = dir.path() / "box.stl";
  WriteStlBinary(box, path);
  EXPECT_EQ(fs::file_size(path), 84u + 50u * box.triangle_count());
  const auto read = ReadMesh(path);
  ExpectSameBox(*read, box);
  // Corners come back in the written order, so the orientation is kept.
  EXPECT_GT(read->SignedVolume(), 0);
  for (std::size_t i = 0; i < read->triangle_count(); ++i)
    EXPECT_TRUE(read->face_normals()[i].isApprox(box.face_normals()[i], 1e-6f));
}

TEST(MeshIo, StlBytesMatchFile) {
  TempDir dir;
  const Mesh box = ReferenceBox();
  const fs::path path = dir.path() / "sub" / "box.stl";
  WriteStlBinary(box, path);
  std::ifstream in(path, std::ios::binary);
  const std::string written((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(written, StlBinaryBytes(box));
  EXPECT_NE(written.rfind("solid", 0), 0u) << "a binary STL header must not start with 'solid'";
  const auto from_memory = ReadMeshFromMemory(written, "stl", "memory.stl");
  ExpectSameBox(*from_memory, box);
}

TEST(MeshIo, AsciiStl) {
  TempDir dir;
  const Mesh box = ReferenceBox();
  const fs::path path = dir.path() / "box_ascii.STL";  // extension is case-insensitive
  WriteText(path, AsciiStl(box));
  ExpectSameBox(*ReadMesh(path), box);
}

TEST(MeshIo, Obj) {
  TempDir dir;
  const Mesh box = ReferenceBox();
  const fs::path path = dir.path() / "box.obj";
  WriteText(path, Obj(box));
  ExpectSameBox(*ReadMesh(path), box);
  ExpectSameBox(*ReadMeshFromMemory(Obj(box), ".OBJ", "memory.obj"), box);
}

TEST(MeshIo, ObjQuadsAreTriangulated) {
  TempDir dir;
  const fs::path path = dir.path() / "quad.obj";
  WriteText(path, "v 0 0 0\nv 2 0 0\nv 2 3 0\nv 0 3 0\nf 1 2 3 4\n");
  const auto mesh = ReadMesh(path);
  EXPECT_EQ(mesh->triangle_count(), 2u);
  EXPECT_EQ(mesh->vertex_count(), 4u);
  EXPECT_NEAR(mesh->area(), 6.0, 1e-9);
  EXPECT_EQ(mesh->CountBoundaryEdges(), 4u);
}

TEST(MeshIo, ObjNodeTransformsAreApplied) {
  // Two objects in one file: both merged, each keeps its own coordinates.
  TempDir dir;
  const fs::path path = dir.path() / "two.obj";
  WriteText(path,
            "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
            "o b\nv 10 0 0\nv 11 0 0\nv 10 1 0\nf 4 5 6\n");
  const auto mesh = ReadMesh(path);
  EXPECT_EQ(mesh->triangle_count(), 2u);
  EXPECT_NEAR(mesh->bounding_box().max().x(), 11.0, 1e-9);
  EXPECT_NEAR(mesh->area(), 1.0, 1e-9);
}

TEST(MeshIo, Ply) {
  TempDir dir;
  const Mesh box = ReferenceBox();
  const fs::path path = dir.path() / "box.ply";
  WriteText(path, AsciiPly(box));
  ExpectSameBox(*ReadMesh(path), box);
}

TEST(MeshIo, WeldToleranceFromOptions) {
  // Two triangles whose shared corners differ by 1e-4 mm.
  TempDir dir;
  const fs::path path = dir.path() / "near.obj";
  WriteText(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1.0001 0 0\nv 1 1 0\nv 0 1.0001 0\nf 1 2 3\nf 4 5 6\n");
  EXPECT_EQ(ReadMesh(path)->vertex_count(), 6u);
  MeshReadOptions options;
  options.build.weld_tolerance_mm = 1e-3;
  EXPECT_EQ(ReadMesh(path, options)->vertex_count(), 4u);
}

TEST(MeshIoErrors, MissingFile) {
  TempDir dir;
  const fs::path path = dir.path() / "missing_part.stl";
  ExpectInputErrorNaming([&] { ReadMesh(path); }, "missing_part.stl");
  ExpectInputErrorNaming([&] { ReadMesh(dir.path() / "missing_part.step"); },
                         "missing_part.step");
}

TEST(MeshIoErrors, GarbageStl) {
  TempDir dir;
  const fs::path path = dir.path() / "garbage.stl";
  WriteText(path, "this is not a mesh at all \x01\x02\x03 just some bytes");
  ExpectInputErrorNaming([&] { ReadMesh(path); }, "garbage.stl");
}

TEST(MeshIoErrors, EmptyFile) {
  TempDir dir;
  const fs::path path = dir.path() / "zero_bytes.ply";
  WriteText(path, "");
  ExpectInputErrorNaming([&] { ReadMesh(path); }, "zero_bytes.ply");
}

TEST(MeshIoErrors, EmptyAsciiStl) {
  TempDir dir;
  const fs::path path = dir.path() / "empty_solid.stl";
  WriteText(path, "solid x\nendsolid x\n");
  ExpectInputErrorNaming([&] { ReadMesh(path); }, "empty_solid.stl");
}

TEST(MeshIoErrors, AllTrianglesDegenerate) {
  TempDir dir;
  const fs::path path = dir.path() / "flat_slivers.stl";
  WriteText(path,
            "solid s\n"
            "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 2 0 0\n"
            "endloop\nendfacet\n"
            "facet normal 0 0 1\nouter loop\nvertex 5 5 5\nvertex 5 5 5\nvertex 6 6 6\n"
            "endloop\nendfacet\n"
            "endsolid s\n");
  ExpectInputErrorNaming([&] { ReadMesh(path); }, "flat_slivers.stl");
}

TEST(MeshIoErrors, UnknownExtension) {
  TempDir dir;
  const fs::path path = dir.path() / "model.xyz";
  WriteText(path, "1 2 3\n");
  ExpectInputErrorNaming([&] { ReadMesh(path); }, "model.xyz");
  ExpectInputErrorNaming([&] { ReadMesh(dir.path() / "no_extension"); }, "no_extension");
  ExpectInputErrorNaming([&] { ReadMeshFromMemory("x", "step", "memory_step"); },
                         "memory_step");
}

TEST(MeshIoErrors, GarbageInMemory) {
  for (const char* extension : {"stl", "obj", "ply"}) {
    const std::string name = std::string("fuzzed.") + extension;
    ExpectInputErrorNaming(
        [&] { ReadMeshFromMemory(std::string("\0\xff garbage \n f 9 9 9\n", 20), extension, name); },
        name);
  }
}

// Assimp 5.2 hangs on the first and reads past the end of the second; both are caught
// before Assimp sees them.
TEST(MeshIoErrors, BrokenPlyHeaderAndBody) {
  ExpectInputErrorNaming(
      [&] { ReadMeshFromMemory("ply\nformat ascii 1.0\nelement vertex 3\nproper", "ply", "cut.ply"); },
      "cut.ply");
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  ExpectInputErrorNaming([&] { ReadMeshFromMemory(header + "\x01\x02", "ply", "short.ply"); },
                         "short.ply");
  // Found by mesh_ply_fuzz: a control character glued to end_header made Assimp loop.
  ExpectInputErrorNaming(
      [&] { ReadMeshFromMemory("ply\nformat ascii 1.0\nelement vertex 3\nend_header\v0 2 0\n", "ply", "vt.ply"); },
      "vt.ply");
  // Found by mesh_ply_fuzz: digits glued to an element name made Assimp allocate ~90 GB.
  ExpectInputErrorNaming(
      [&] { ReadMeshFromMemory("ply\nformat ascii 1.0\nelement 111111111111vertex 3\nproperty float x\nend_header\n5 0\n", "ply", "glued.ply"); },
      "glued.ply");
  ExpectInputErrorNaming(
      [&] { ReadMeshFromMemory("ply\nformat ascii 1.0\nelement vertex 99999999\nproperty float x\nend_header\n5 0\n", "ply", "short.ply"); },
      "short.ply");
  // The same header with a complete body reads.
  std::string body;
  const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  body.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
  body.push_back(3);
  const std::int32_t indices[3] = {0, 1, 2};
  body.append(reinterpret_cast<const char*>(indices), sizeof indices);
  const auto mesh = ReadMeshFromMemory(header + body, "ply", "full.ply");
  EXPECT_EQ(mesh->triangle_count(), 1u);
  EXPECT_NEAR(mesh->area(), 0.5, 1e-9);
}

TEST(MeshIoErrors, ObjIndexOutOfRange) {
  ExpectInputErrorNaming([&] { ReadMeshFromMemory("v 0 0 0\nv 1 0 0\nf 1 2 7\n", "obj", "bad.obj"); },
                         "bad.obj");
}

// Real files: read unscaled (STL carries no unit).
TEST(MeshIoShared, RobotiqMetresAndMillimetres) {
  CADINSPECT_REQUIRE_SHARED("cad/robotiq");
  const std::string base = "cad/robotiq/robotiq_2f_140_gripper_visualization/meshes/";
  const auto metres = ReadMesh(SharedData(base + "visual/robotiq_arg2f_base_link.stl"));
  EXPECT_GT(metres->triangle_count(), 10000u);
  const Eigen::Vector3d metres_extent = metres->bounding_box().sizes();
  EXPECT_NEAR(metres_extent.x(), 0.075, 1e-3);
  EXPECT_NEAR(metres_extent.y(), 0.0849, 1e-3);
  EXPECT_NEAR(metres_extent.z(), 0.0927, 1e-3);

  const auto millimetres = ReadMesh(SharedData(base + "visual/robotiq_arg2f_coupling.stl"));
  const Eigen::Vector3d mm_extent = millimetres->bounding_box().sizes();
  EXPECT_NEAR(mm_extent.x(), 75.0, 1e-2);
  EXPECT_NEAR(mm_extent.z(), 13.9, 1e-2);
  EXPECT_NEAR(millimetres->bounding_box().min().x(), -37.5, 1e-2);
}

TEST(MeshIoShared, RobotiqAllFilesRead) {
  CADINSPECT_REQUIRE_SHARED("cad/robotiq");
  int count = 0;
  for (const auto& entry : fs::recursive_directory_iterator(SharedData("cad/robotiq"))) {
    if (entry.path().extension() != ".stl") continue;
    const auto mesh = ReadMesh(entry.path());
    EXPECT_GT(mesh->triangle_count(), 0u) << entry.path();
    EXPECT_LT(mesh->bounding_box().sizes().maxCoeff(), 80.0) << entry.path();
    ++count;
  }
  EXPECT_GE(count, 20);
}

TEST(MeshIoShared, VispCubeIsClosed84mm) {
  CADINSPECT_REQUIRE_SHARED("cad/visp/cube/cube.stl");
  const auto cube = ReadMesh(SharedData("cad/visp/cube/cube.stl"));
  EXPECT_EQ(cube->triangle_count(), 12u);
  EXPECT_EQ(cube->vertex_count(), 8u);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(cube->bounding_box().sizes()[k], 84.0, 1e-4);
  EXPECT_EQ(cube->CountBoundaryEdges(), 0u);
  EXPECT_NEAR(cube->area(), 6 * 84.0 * 84.0, 1e-3);
  EXPECT_NEAR(std::abs(cube->SignedVolume()), 84.0 * 84.0 * 84.0, 1e-1);
}

TEST(MeshIoShared, VispCylinderIsClosed) {
  CADINSPECT_REQUIRE_SHARED("cad/visp/cube/cube_and_cylinder_cylinder0.stl");
  const auto cylinder = ReadMesh(SharedData("cad/visp/cube/cube_and_cylinder_cylinder0.stl"));
  EXPECT_NEAR(cylinder->bounding_box().sizes().z(), 250.0, 1e-3);
  EXPECT_NEAR(cylinder->bounding_box().sizes().x(), 80.0, 1e-3);
  EXPECT_EQ(cylinder->CountBoundaryEdges(), 0u);
}

TEST(MeshIoShared, VispCastlePartsAreOpen) {
  CADINSPECT_REQUIRE_SHARED("cad/visp/castle");
  for (const char* name : {"chateau_floor", "chateau_tower", "chateau_front_door", "chateau_slope"}) {
    const auto part = ReadMesh(SharedData(std::string("cad/visp/castle/") + name + ".stl"));
    EXPECT_GT(part->CountBoundaryEdges(), 0u) << name;
    EXPECT_GT(part->area(), 100.0) << name;
  }
  const auto tower = ReadMesh(SharedData("cad/visp/castle/chateau_tower.stl"));
  EXPECT_NEAR(tower->bounding_box().sizes().y(), 98.0, 1e-2);
}

}  // namespace
}  // namespace cadinspect
