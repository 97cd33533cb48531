#include "cadinspect/geometry/step_reader.h"

#include <BRepPrimAPI_MakeBox.hxx>
#include <IFSelect_ReturnStatus.hxx>
#include <Message.hxx>
#include <Message_Messenger.hxx>
#include <Message_PrinterOStream.hxx>
#include <STEPCAFControl_Writer.hxx>
#include <STEPControl_StepModelType.hxx>
#include <TDF_Label.hxx>
#include <TDataStd_Name.hxx>
#include <TDocStd_Document.hxx>
#include <TopLoc_Location.hxx>
#include <TopoDS_Shape.hxx>
#include <XCAFApp_Application.hxx>
#include <XCAFDoc_DocumentTool.hxx>
#include <XCAFDoc_ShapeTool.hxx>
#include <gp_Ax1.hxx>
#include <gp_Trsf.hxx>
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <numbers>
#include <set>

#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

namespace fs = std::filesystem;
using cadinspect::testing::SharedData;
using cadinspect::testing::TempDir;

gp_Trsf ToTrsf(const Rigid3& pose) {
  gp_Trsf trsf;
  const auto& r = pose.rotation();
  const auto& t = pose.translation();
  trsf.SetValues(r(0, 0), r(0, 1), r(0, 2), t.x(), r(1, 0), r(1, 1), r(1, 2), t.y(), r(2, 0),
                 r(2, 1), r(2, 2), t.z());
  return trsf;
}

// Poses of the generated file: two boxes in the root, one more in a sub-assembly.
const Rigid3 kWorldFromLeft = Rigid3::Translation({100, 0, 0});
const Rigid3 kWorldFromRight =
    Rigid3::Translation({0, 50, 5}) * Rigid3::AxisAngle({0, 0, 1}, std::numbers::pi / 2);
const Rigid3 kWorldFromHolder =
    Rigid3::Translation({-20, 7.5, 3}) * Rigid3::AxisAngle({1, 1, 0}, 0.3);
const Rigid3 kHolderFromInner =
    Rigid3::Translation({1, 2, 3}) * Rigid3::AxisAngle({0, 1, 0}, -1.1);

// Writes a STEP file with OpenCASCADE: product "block" (a 10 x 20 x 30 box), used by
// instances "left" and "right" in root "pair" and by "inner" in sub-assembly "holder"
// (instance "holder_a"). Returns false when writing fails.
bool WriteTwoBoxStep(const fs::path& path) {
  // The writer reports its statistics on stdout; tests stay quiet.
  Message::DefaultMessenger()->RemovePrinters(STANDARD_TYPE(Message_PrinterOStream));
  Handle(XCAFApp_Application) application = XCAFApp_Application::GetApplication();
  Handle(TDocStd_Document) document;
  application->NewDocument("MDTV-XCAF", document);
  Handle(XCAFDoc_ShapeTool) shapes = XCAFDoc_DocumentTool::ShapeTool(document->Main());
  const TopoDS_Shape box = BRepPrimAPI_MakeBox(10.0, 20.0, 30.0).Shape();
  const TDF_Label block = shapes->AddShape(box, Standard_False);
  TDataStd_Name::Set(block, "block");
  const TDF_Label holder = shapes->NewShape();
  TDataStd_Name::Set(holder, "holder");
  TDataStd_Name::Set(shapes->AddComponent(holder, block, TopLoc_Location(ToTrsf(kHolderFromInner))),
                     "inner");
  const TDF_Label pair = shapes->NewShape();
  TDataStd_Name::Set(pair, "pair");
  TDataStd_Name::Set(shapes->AddComponent(pair, block, TopLoc_Location(ToTrsf(kWorldFromLeft))),
                     "left");
  TDataStd_Name::Set(shapes->AddComponent(pair, block, TopLoc_Location(ToTrsf(kWorldFromRight))),
                     "right");
  TDataStd_Name::Set(shapes->AddComponent(pair, holder, TopLoc_Location(ToTrsf(kWorldFromHolder))),
                     "holder_a");
  shapes->UpdateAssemblies();
  STEPCAFControl_Writer writer;
  writer.SetNameMode(Standard_True);
  const bool ok = writer.Transfer(document, STEPControl_AsIs) &&
                  writer.Write(path.string().c_str()) == IFSelect_RetDone;
  application->Close(document);
  return ok;
}

void ExpectPoseNear(const Rigid3& actual, const Rigid3& expected, double tolerance) {
  EXPECT_LT(actual.RotationAngleTo(expected), tolerance);
  EXPECT_LT(actual.TranslationDistanceTo(expected), tolerance)
      << actual.translation().transpose() << " vs " << expected.translation().transpose();
}

Eigen::AlignedBox3d WorldBox(const Part& part) {
  return part.mesh->Transformed(part.world_from_part).bounding_box();
}

TEST(StepReader, GeneratedFileComesBackExactly) {
  TempDir dir;
  const fs::path path = dir.path() / "two_boxes.step";
  ASSERT_TRUE(WriteTwoBoxStep(path));
  const Assembly assembly = ReadStepAssembly(path);
  EXPECT_EQ(assembly.name, "pair");
  ASSERT_EQ(assembly.parts.size(), 3u);
  // Product names, numbered in tree order.
  const Part& left = assembly.GetPart("block_1");
  const Part& right = assembly.GetPart("block_2");
  const Part& inner = assembly.GetPart("block_3");
  ExpectPoseNear(left.world_from_part, kWorldFromLeft, 1e-6);
  ExpectPoseNear(right.world_from_part, kWorldFromRight, 1e-6);
  ExpectPoseNear(inner.world_from_part, kWorldFromHolder * kHolderFromInner, 1e-6);
  EXPECT_TRUE(left.tree_path.empty());
  EXPECT_EQ(inner.tree_path, std::vector<std::string>{"holder_a"});
  // One prototype: one shared mesh, in the prototype's frame.
  EXPECT_EQ(left.mesh.get(), right.mesh.get());
  EXPECT_EQ(left.mesh.get(), inner.mesh.get());
  EXPECT_EQ(left.mesh_source, path.string() + "#block");
  EXPECT_TRUE(left.inspect);
  const auto& box = left.mesh->bounding_box();
  EXPECT_TRUE(box.min().isApprox(Eigen::Vector3d::Zero(), 1e-6)) << box.min().transpose();
  EXPECT_NEAR(box.max().x(), 10.0, 1e-6);
  EXPECT_NEAR(box.max().y(), 20.0, 1e-6);
  EXPECT_NEAR(box.max().z(), 30.0, 1e-6);
  EXPECT_EQ(left.mesh->CountBoundaryEdges(), 0u);
  EXPECT_NEAR(left.mesh->SignedVolume(), 6000.0, 1e-3);
  EXPECT_NEAR(left.mesh->area(), 2 * (200.0 + 300.0 + 600.0), 1e-3);
}

TEST(StepReader, InstanceNamesOnRequest) {
  TempDir dir;
  const fs::path path = dir.path() / "two_boxes.stp";
  ASSERT_TRUE(WriteTwoBoxStep(path));
  StepReadOptions options;
  options.use_instance_names = true;
  options.inspect_all = false;
  const Assembly assembly = ReadStepAssembly(path, options);
  ASSERT_EQ(assembly.parts.size(), 3u);
  ExpectPoseNear(assembly.GetPart("left").world_from_part, kWorldFromLeft, 1e-6);
  ExpectPoseNear(assembly.GetPart("right").world_from_part, kWorldFromRight, 1e-6);
  ExpectPoseNear(assembly.GetPart("inner").world_from_part, kWorldFromHolder * kHolderFromInner,
                 1e-6);
  EXPECT_FALSE(assembly.GetPart("left").inspect);
}

TEST(StepReader, ReadMeshMergesInTheFileFrame) {
  TempDir dir;
  const fs::path path = dir.path() / "two_boxes.STEP";
  ASSERT_TRUE(WriteTwoBoxStep(path));
  const Assembly assembly = ReadStepAssembly(path);
  const auto merged = ReadMesh(path);
  EXPECT_EQ(merged->triangle_count(), assembly.TriangleCount());
  EXPECT_NEAR(merged->SignedVolume(), 3 * 6000.0, 1e-2);
  EXPECT_TRUE(merged->bounding_box().isApprox(assembly.WorldBoundingBox(), 1e-5));
}

TEST(StepReaderErrors, MissingAndGarbage) {
  TempDir dir;
  try {
    ReadStepAssembly(dir.path() / "absent_model.step");
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("absent_model.step"), std::string::npos);
  }
  const fs::path garbage = dir.path() / "garbage_model.stp";
  std::ofstream(garbage) << "ISO-10303-21;\nthis is not STEP\n";
  try {
    ReadStepAssembly(garbage);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("garbage_model.stp"), std::string::npos);
  }
}

// The AS1 assembly: as1 = rod-assembly (2 nuts, rod), 2 x l-bracket-assembly
// (3 x nut-bolt-assembly (bolt, nut), l-bracket), plate.
TEST(StepReaderShared, As1) {
  CADINSPECT_REQUIRE_SHARED("cad/as1-oc-214.stp");
  const fs::path path = SharedData("cad/as1-oc-214.stp");
  const Assembly assembly = ReadStepAssembly(path);
  EXPECT_EQ(assembly.name, "as1");
  ASSERT_EQ(assembly.parts.size(), 18u);
  std::map<std::string, int> instances_of_product;
  std::set<const Mesh*> meshes;
  for (const Part& part : assembly.parts) {
    const std::string product = part.mesh_source.substr(part.mesh_source.find('#') + 1);
    ++instances_of_product[product];
    meshes.insert(part.mesh.get());
    EXPECT_EQ(part.mesh_source.substr(0, part.mesh_source.find('#')), path.string());
  }
  EXPECT_EQ(instances_of_product,
            (std::map<std::string, int>{
                {"plate", 1}, {"rod", 1}, {"l-bracket", 2}, {"bolt", 6}, {"nut", 8}}));
  EXPECT_EQ(meshes.size(), 5u);  // one mesh per prototype

  std::set<std::string> names;
  for (const Part& part : assembly.parts) names.insert(part.name);
  const std::set<std::string> expected_names = {
      "plate",  "rod",    "l-bracket_1", "l-bracket_2", "bolt_1", "bolt_2",
      "bolt_3", "bolt_4", "bolt_5",      "bolt_6",      "nut_1",  "nut_2",
      "nut_3",  "nut_4",  "nut_5",       "nut_6",       "nut_7",  "nut_8"};
  EXPECT_EQ(names, expected_names);

  const Part& plate = assembly.GetPart("plate");
  EXPECT_TRUE(plate.tree_path.empty());
  EXPECT_EQ(assembly.GetPart("rod").tree_path, std::vector<std::string>{"rod-assembly_1"});
  EXPECT_EQ(assembly.GetPart("bolt_1").tree_path,
            (std::vector<std::string>{"l-bracket-assembly_1", "nut-bolt-assembly_1"}));
  EXPECT_EQ(assembly.GetPart("bolt_6").tree_path,
            (std::vector<std::string>{"l-bracket-assembly_2", "nut-bolt-assembly_3"}));

  // Plate: 180 x 150 x 20 at the origin.
  const Eigen::AlignedBox3d plate_box = WorldBox(plate);
  EXPECT_TRUE(plate_box.min().isApprox(Eigen::Vector3d(0, 0, 0), 1e-3) ||
              plate_box.min().norm() < 1e-3);
  EXPECT_NEAR(plate_box.max().x(), 180.0, 1e-3);
  EXPECT_NEAR(plate_box.max().y(), 150.0, 1e-3);
  EXPECT_NEAR(plate_box.max().z(), 20.0, 1e-3);

  // Bolts: one mesh, six different placements, each through the plate (z -4..33) and
  // inside its outline.
  const Part& bolt_1 = assembly.GetPart("bolt_1");
  for (int i = 1; i <= 6; ++i) {
    const Part& bolt = assembly.GetPart("bolt_" + std::to_string(i));
    EXPECT_EQ(bolt.mesh.get(), bolt_1.mesh.get());
    if (i > 1) {
      EXPECT_GT(bolt.world_from_part.TranslationDistanceTo(bolt_1.world_from_part), 10.0);
    }
    const Eigen::AlignedBox3d box = WorldBox(bolt);
    EXPECT_TRUE(box.intersects(plate_box)) << bolt.name;
    EXPECT_NEAR(box.min().z(), -4.0, 1e-2) << bolt.name;
    EXPECT_NEAR(box.max().z(), 33.0, 1e-2) << bolt.name;
    EXPECT_GT(box.min().x(), plate_box.min().x()) << bolt.name;
    EXPECT_LT(box.max().x(), plate_box.max().x()) << bolt.name;
    EXPECT_GT(box.min().y(), plate_box.min().y()) << bolt.name;
    EXPECT_LT(box.max().y(), plate_box.max().y()) << bolt.name;
  }
  EXPECT_NEAR(bolt_1.world_from_part.translation().x(), 25.0, 1e-6);
  EXPECT_NEAR(bolt_1.world_from_part.translation().y(), 75.0, 1e-6);
  EXPECT_NEAR(bolt_1.world_from_part.translation().z(), 33.0, 1e-6);

  // The rod spans the assembly in x, above the plate.
  const Eigen::AlignedBox3d rod_box = WorldBox(assembly.GetPart("rod"));
  EXPECT_NEAR(rod_box.min().x(), -10.0, 1e-2);
  EXPECT_NEAR(rod_box.max().x(), 190.0, 1e-2);
  EXPECT_GT(rod_box.min().z(), plate_box.max().z());

  const Eigen::AlignedBox3d world = assembly.WorldBoundingBox();
  EXPECT_NEAR(world.min().x(), -10.0, 0.1);
  EXPECT_NEAR(world.max().x(), 190.0, 0.1);
  EXPECT_NEAR(world.max().y(), 150.0, 0.1);
  EXPECT_NEAR(world.max().z(), 80.0, 0.1);

  // Closed solids after welding the face triangulations.
  for (const Mesh* mesh : meshes) {
    EXPECT_EQ(mesh->CountBoundaryEdges(), 0u);
    EXPECT_GT(mesh->SignedVolume(), 0.0);
  }
}

TEST(StepReaderShared, As1AsOneMesh) {
  CADINSPECT_REQUIRE_SHARED("cad/as1-oc-214.stp");
  const fs::path path = SharedData("cad/as1-oc-214.stp");
  const auto mesh = ReadMesh(path);
  const Assembly assembly = ReadStepAssembly(path);
  EXPECT_EQ(mesh->triangle_count(), assembly.TriangleCount());
  EXPECT_NEAR(mesh->bounding_box().max().x(), 190.0, 0.1);
  EXPECT_NEAR(mesh->bounding_box().min().z(), -4.0, 0.1);
}

}  // namespace
}  // namespace cadinspect
