#include "cadinspect/io/dataset.h"

#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {

namespace fs = std::filesystem;

cv::Mat Dataset::LoadImage(const View& view) const {
  const Camera& camera = views.CameraOf(view);
  const int index = views.FindView(view.id);
  return ReadGreyImage(ImagePath(view), camera.width(), camera.height(),
                       (root / "views.json").string(),
                       "views[" + std::to_string(index) + "].image");
}

Dataset ReadDataset(const fs::path& folder, const DatasetReadOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw InputError(folder.string(), "", "expected a dataset folder");
  Dataset dataset;
  dataset.root = folder;
  const fs::path assembly_file = folder / "assembly.json";
  const fs::path views_file = folder / "views.json";
  if (!fs::exists(assembly_file))
    throw InputError(assembly_file.string(), "", "missing: a dataset folder needs assembly.json");
  if (!fs::exists(views_file))
    throw InputError(views_file.string(), "", "missing: a dataset folder needs views.json");
  dataset.assembly = ReadAssemblyJson(assembly_file, options.mesh);
  dataset.views = ReadViewsJson(views_file);
  for (std::size_t i = 0; i < dataset.views.views.size(); ++i) {
    const View& view = dataset.views.views[i];
    const std::string key = "views[" + std::to_string(i) + "].image";
    const fs::path image = folder / view.image;
    if (!fs::exists(image))
      throw InputError(views_file.string(), key, "image file " + image.string() + " not found");
    if (options.check_images) dataset.LoadImage(view);
  }
  const fs::path truth_file = folder / "truth.json";
  if (options.read_truth && fs::exists(truth_file)) {
    Truth truth = ReadTruthJson(truth_file);
    for (const Part& part : dataset.assembly.parts) {
      if (part.inspect && !truth.parts.count(part.name))
        throw InputError(truth_file.string(), "parts." + part.name,
                         "missing: every part with inspect true needs a truth entry");
    }
    for (const auto& [name, entry] : truth.parts) {
      if (dataset.assembly.FindPart(name) < 0)
        throw InputError(truth_file.string(), "parts." + name,
                         "names no part of assembly.json");
    }
    for (const auto& [id, pose] : truth.cam_from_world) {
      if (dataset.views.FindView(id) < 0)
        throw InputError(truth_file.string(), "cam_from_world." + id, "names no view of views.json");
    }
    dataset.truth = std::move(truth);
  }
  return dataset;
}

void WriteDataset(const fs::path& folder, const Assembly& assembly, const ViewSet& views,
                  const std::vector<cv::Mat>& images, const std::optional<Truth>& truth,
                  bool overwrite) {
  CADINSPECT_CHECK_EQ(images.size(), views.views.size());
  WriteFolderAtomically(folder, overwrite, [&](const fs::path& staging) {
    WriteAssemblyFolder(assembly, staging);
    for (std::size_t i = 0; i < views.views.size(); ++i) {
      const View& view = views.views[i];
      const Camera& camera = views.CameraOf(view);
      CADINSPECT_CHECK(images[i].cols == camera.width() && images[i].rows == camera.height())
          << "image of view " << view.id << " has the wrong size";
      ResolveInside(staging, view.image, "views.json", "views[" + std::to_string(i) + "].image");
      WriteImage(staging / view.image, images[i]);
    }
    WriteJsonFile(staging / "views.json", ViewsToJson(views));
    if (truth) WriteJsonFile(staging / "truth.json", TruthToJson(*truth));
  });
}

}  // namespace cadinspect
