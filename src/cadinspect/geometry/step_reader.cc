#include "cadinspect/geometry/step_reader.h"

#include <BRepMesh_IncrementalMesh.hxx>
#include <BRep_Tool.hxx>
#include <IFSelect_ReturnStatus.hxx>
#include <Interface_Static.hxx>
#include <Message.hxx>
#include <Message_Messenger.hxx>
#include <Message_Printer.hxx>
#include <Message_PrinterOStream.hxx>
#include <Poly_Triangulation.hxx>
#include <STEPCAFControl_Reader.hxx>
#include <Standard_Failure.hxx>
#include <TCollection_AsciiString.hxx>
#include <TDF_Label.hxx>
#include <TDF_LabelSequence.hxx>
#include <TDF_Tool.hxx>
#include <TDataStd_Name.hxx>
#include <TDocStd_Document.hxx>
#include <TopExp_Explorer.hxx>
#include <TopLoc_Location.hxx>
#include <TopoDS.hxx>
#include <TopoDS_Face.hxx>
#include <TopoDS_Shape.hxx>
#include <UnitsMethods_LengthUnit.hxx>
#include <XCAFApp_Application.hxx>
#include <XCAFDoc_DocumentTool.hxx>
#include <XCAFDoc_ShapeTool.hxx>
#include <gp_Trsf.hxx>

#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <numbers>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/log.h"

namespace cadinspect {
namespace {

namespace fs = std::filesystem;

// OpenCASCADE prints its messages to stdout by default; library code does not print,
// so they go to the log instead.
// The first failure message is also kept, while a read on this thread asks for it, to be
// quoted in the InputError.
thread_local std::string* first_failure = nullptr;

class LogPrinter : public Message_Printer {
 protected:
  void send(const TCollection_AsciiString& text, const Message_Gravity gravity) const override {
    Log().debug("OpenCASCADE: {}", text.ToCString());
    if (gravity >= Message_Fail && first_failure != nullptr && first_failure->empty())
      *first_failure = text.ToCString();
  }
};

// Collects the first OpenCASCADE failure message while it lives.
class FailureCapture {
 public:
  FailureCapture() { first_failure = &message_; }
  ~FailureCapture() { first_failure = nullptr; }
  FailureCapture(const FailureCapture&) = delete;
  FailureCapture& operator=(const FailureCapture&) = delete;
  // ": <message>" without the decoration of OpenCASCADE's parser, or "".
  std::string Suffix() const {
    std::string text = message_;
    for (const char* decoration : {"****", "ERR StepFile :"}) {
      for (auto at = text.find(decoration); at != std::string::npos; at = text.find(decoration))
        text.erase(at, std::strlen(decoration));
    }
    const auto first = text.find_first_not_of(" \n\t");
    const auto last = text.find_last_not_of(" \n\t");
    return first == std::string::npos ? "" : ": " + text.substr(first, last - first + 1);
  }

 private:
  std::string message_;
};

void RouteOcctMessagesToLog() {
  static std::once_flag once;
  std::call_once(once, [] {
    const Handle(Message_Messenger)& messenger = Message::DefaultMessenger();
    messenger->RemovePrinters(STANDARD_TYPE(Message_PrinterOStream));
    messenger->AddPrinter(new LogPrinter());
  });
}

// OpenCASCADE's STEP settings (Interface_Static) are process-wide: one read at a time.
std::mutex& StepMutex() {
  static std::mutex mutex;
  return mutex;
}

std::string LabelName(const TDF_Label& label) {
  Handle(TDataStd_Name) name;
  if (!label.FindAttribute(TDataStd_Name::GetID(), name)) return "";
  return TCollection_AsciiString(name->Get()).ToCString();
}

std::string LabelEntry(const TDF_Label& label) {
  TCollection_AsciiString entry;
  TDF_Tool::Entry(label, entry);
  return entry.ToCString();
}

Rigid3 RigidFromLocation(const TopLoc_Location& location, const std::string& file,
                         const std::string& product) {
  const gp_Trsf trsf = location.Transformation();
  Eigen::Matrix3d rotation;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rotation(r, c) = trsf.Value(r + 1, c + 1);
  const gp_XYZ t = trsf.TranslationPart();
  const Eigen::Vector3d translation(t.X(), t.Y(), t.Z());
  if (std::abs(trsf.ScaleFactor() - 1.0) > 1e-9 || trsf.IsNegative() ||
      rotation.determinant() <= 0 || !rotation.allFinite() || !translation.allFinite() ||
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() >
          1e-6) {
    throw InputError(file, "",
                     "expected a rigid placement (no scale or mirror) for an instance of '" +
                         product + "'");
  }
  return Rigid3::FromNoisyRotation(rotation, translation);
}

// Tessellates a prototype shape in its own frame. Null when it has no triangle (a
// product made of curves or points only).
std::shared_ptr<const Mesh> TessellatePrototype(const TopoDS_Shape& shape,
                                                const std::string& source,
                                                const StepReadOptions& options) {
  BRepMesh_IncrementalMesh mesher(shape, options.chordal_tolerance_mm, Standard_False,
                                  options.angular_tolerance_deg * std::numbers::pi / 180.0,
                                  Standard_False);
  std::vector<Eigen::Vector3f> corners;
  for (TopExp_Explorer explorer(shape, TopAbs_FACE); explorer.More(); explorer.Next()) {
    const TopoDS_Face& face = TopoDS::Face(explorer.Current());
    TopLoc_Location location;
    const Handle(Poly_Triangulation) triangulation = BRep_Tool::Triangulation(face, location);
    if (triangulation.IsNull()) continue;
    const gp_Trsf trsf = location.Transformation();
    const bool reversed = face.Orientation() == TopAbs_REVERSED;
    const int node_count = triangulation->NbNodes();
    for (int i = 1; i <= triangulation->NbTriangles(); ++i) {
      int n[3];
      triangulation->Triangle(i).Get(n[0], n[1], n[2]);
      if (reversed) std::swap(n[1], n[2]);
      for (int k = 0; k < 3; ++k) {
        if (n[k] < 1 || n[k] > node_count) continue;
        const gp_Pnt p = triangulation->Node(n[k]).Transformed(trsf);
        corners.emplace_back(static_cast<float>(p.X()), static_cast<float>(p.Y()),
                             static_cast<float>(p.Z()));
      }
      if (corners.size() % 3 != 0) corners.resize(corners.size() / 3 * 3);
    }
  }
  if (corners.empty()) return nullptr;
  try {
    return std::make_shared<const Mesh>(Mesh::FromSoup(corners, source, options.build));
  } catch (const InputError&) {
    return nullptr;  // all triangles degenerate: treated as a product without surface
  }
}

// Closes an XCAF document when leaving the scope, so that the application forgets it.
struct DocumentCloser {
  Handle(XCAFApp_Application) application;
  Handle(TDocStd_Document) document;
  ~DocumentCloser() {
    try {
      if (!document.IsNull()) application->Close(document);
    } catch (const Standard_Failure&) {
    }
  }
};

// A leaf instance found while walking the tree, before its name is made unique.
struct Leaf {
  std::string base_name;
  std::string product;
  TDF_Label prototype;
  Rigid3 world_from_part;
  std::vector<std::string> tree_path;
};

class TreeWalker {
 public:
  TreeWalker(std::string file, const StepReadOptions& options)
      : file_(std::move(file)), options_(options) {}

  // `label` is a reference (an instance) or, at the top, a free shape.
  void Walk(const TDF_Label& label, const TopLoc_Location& world_from_parent,
            std::vector<std::string> tree_path, bool is_root) {
    TDF_Label prototype = label;
    TopLoc_Location world_from_here = world_from_parent;
    if (XCAFDoc_ShapeTool::IsReference(label)) {
      XCAFDoc_ShapeTool::GetReferredShape(label, prototype);
      world_from_here = world_from_parent * XCAFDoc_ShapeTool::GetLocation(label);
    }
    const std::string product = LabelName(prototype);
    std::string instance = LabelName(label);
    if (instance.empty()) instance = product;
    if (XCAFDoc_ShapeTool::IsAssembly(prototype)) {
      if (!is_root) tree_path.push_back(SanitizePartName(instance));
      TDF_LabelSequence components;
      XCAFDoc_ShapeTool::GetComponents(prototype, components);
      for (int i = 1; i <= components.Length(); ++i)
        Walk(components(i), world_from_here, tree_path, false);
      return;
    }
    Leaf leaf;
    leaf.base_name = SanitizePartName(options_.use_instance_names ? instance : product);
    leaf.product = product;
    leaf.prototype = prototype;
    leaf.world_from_part = RigidFromLocation(world_from_here, file_, product);
    leaf.tree_path = std::move(tree_path);
    leaves_.push_back(std::move(leaf));
  }

  std::vector<Leaf>& leaves() { return leaves_; }

 private:
  std::string file_;
  const StepReadOptions& options_;
  std::vector<Leaf> leaves_;
};

// Unique names: a base name used once is kept; repeated ones become base_1, base_2, ...
// in tree order, skipping names that are taken.
std::vector<std::string> UniqueNames(const std::vector<Leaf>& leaves) {
  std::map<std::string, int> uses;
  for (const auto& leaf : leaves) ++uses[leaf.base_name];
  std::set<std::string> taken;
  for (const auto& [name, count] : uses)
    if (count == 1) taken.insert(name);
  std::map<std::string, int> next;
  std::vector<std::string> names;
  names.reserve(leaves.size());
  for (const auto& leaf : leaves) {
    if (uses[leaf.base_name] == 1) {
      names.push_back(leaf.base_name);
      continue;
    }
    std::string name;
    do {
      name = leaf.base_name + "_" + std::to_string(++next[leaf.base_name]);
    } while (taken.count(name) > 0);
    taken.insert(name);
    names.push_back(name);
  }
  return names;
}

}  // namespace

void StepReadOptions::Check() const {
  CADINSPECT_CHECK(chordal_tolerance_mm > 0) << "StepReadOptions::chordal_tolerance_mm must be > 0";
  CADINSPECT_CHECK(angular_tolerance_deg > 0 && angular_tolerance_deg < 180)
      << "StepReadOptions::angular_tolerance_deg must be in (0, 180)";
  CADINSPECT_CHECK(build.weld_tolerance_mm >= 0)
      << "StepReadOptions::build.weld_tolerance_mm must be >= 0";
  CADINSPECT_CHECK(build.min_triangle_area_mm2 >= 0)
      << "StepReadOptions::build.min_triangle_area_mm2 must be >= 0";
}

Assembly ReadStepAssembly(const fs::path& path, const StepReadOptions& options) {
  options.Check();
  const std::string file = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw InputError(file, "", "expected an existing STEP file");
  RouteOcctMessagesToLog();
  std::lock_guard<std::mutex> lock(StepMutex());
  const FailureCapture failure_capture;
  try {
    Handle(XCAFApp_Application) application = XCAFApp_Application::GetApplication();
    Handle(TDocStd_Document) document;
    application->NewDocument("MDTV-XCAF", document);
    const DocumentCloser closer{application, document};
    // Millimetres: the document's unit, and the unit OpenCASCADE converts STEP into.
    XCAFDoc_DocumentTool::SetLengthUnit(document, 1.0, UnitsMethods_LengthUnit_Millimeter);
    Interface_Static::SetCVal("xstep.cascade.unit", "MM");
    STEPCAFControl_Reader reader;
    reader.SetNameMode(true);
    reader.SetColorMode(false);
    reader.SetLayerMode(false);
    if (reader.ReadFile(file.c_str()) != IFSelect_RetDone) {
      throw InputError(file, "", "expected a readable STEP file, parsing failed" +
                                     failure_capture.Suffix());
    }
    if (!reader.Transfer(document)) {
      throw InputError(file, "", "expected a STEP file with shapes, transfer failed" +
                                     failure_capture.Suffix());
    }
    Handle(XCAFDoc_ShapeTool) shape_tool = XCAFDoc_DocumentTool::ShapeTool(document->Main());
    TDF_LabelSequence roots;
    shape_tool->GetFreeShapes(roots);
    if (roots.IsEmpty()) {
      throw InputError(file, "", "expected a STEP file with shapes, found none");
    }

    Assembly assembly;
    const std::string root_name = roots.Length() == 1 ? LabelName(roots(1)) : std::string();
    assembly.name = root_name.empty() ? SanitizePartName(path.stem().string())
                                      : SanitizePartName(root_name);
    TreeWalker walker(file, options);
    for (int i = 1; i <= roots.Length(); ++i) walker.Walk(roots(i), TopLoc_Location(), {}, true);
    const std::vector<Leaf>& leaves = walker.leaves();
    const std::vector<std::string> names = UniqueNames(leaves);

    std::map<std::string, std::shared_ptr<const Mesh>> mesh_of_prototype;
    for (std::size_t i = 0; i < leaves.size(); ++i) {
      const Leaf& leaf = leaves[i];
      const std::string source = file + "#" + leaf.product;
      const std::string entry = LabelEntry(leaf.prototype);
      auto found = mesh_of_prototype.find(entry);
      if (found == mesh_of_prototype.end()) {
        found = mesh_of_prototype
                    .emplace(entry, TessellatePrototype(XCAFDoc_ShapeTool::GetShape(leaf.prototype),
                                                        source, options))
                    .first;
      }
      if (found->second == nullptr) {
        Log().warn("{}: product '{}' has no surface to tessellate; skipped", file, leaf.product);
        continue;
      }
      Part part;
      part.name = names[i];
      part.mesh = found->second;
      part.mesh_source = source;
      part.world_from_part = leaf.world_from_part;
      part.inspect = options.inspect_all;
      part.tree_path = leaf.tree_path;
      assembly.AddPart(std::move(part));
    }
    if (assembly.parts.empty())
      throw InputError(file, "", "expected a STEP file with surfaces, found no triangle");
    Log().debug("{}: {} parts, {} prototypes, {} triangles", file, assembly.parts.size(),
                mesh_of_prototype.size(), assembly.TriangleCount());
    return assembly;
  } catch (const Standard_Failure& failure) {
    throw InputError(file, "",
                     std::string("expected a valid STEP file (OpenCASCADE: ") +
                         failure.GetMessageString() + ")");
  }
}

}  // namespace cadinspect
