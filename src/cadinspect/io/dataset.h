// Dataset folders (FORMATS.md): assembly.json + views.json + images/ [+ truth.json].
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/io/truth_json.h"
#include "cadinspect/io/views_json.h"

namespace cadinspect {

struct DatasetReadOptions {
  bool check_images = true;  // open every image and check its size against its camera
  bool read_truth = false;   // read truth.json when present (evaluation only)
  MeshReadOptions mesh;      // how meshes are read
};

struct Dataset {
  std::filesystem::path root;
  Assembly assembly;
  ViewSet views;
  std::optional<Truth> truth;

  std::filesystem::path ImagePath(const View& view) const { return root / view.image; }
  // The view's image as 8-bit grey, checked against its camera's size.
  cv::Mat LoadImage(const View& view) const;
};

// InputError naming the file and key for anything malformed, including an image whose
// size differs from its camera's, and (with truth) an inspected part without a truth
// entry or a truth entry naming no part.
Dataset ReadDataset(const std::filesystem::path& folder, const DatasetReadOptions& options = {});

// Writes a whole dataset folder atomically: everything goes to a temporary sibling
// folder first, which replaces `folder` at the end. An existing non-empty folder is an
// InputError unless overwrite. images[i] is the image of views.views[i] (8-bit).
void WriteDataset(const std::filesystem::path& folder, const Assembly& assembly,
                  const ViewSet& views, const std::vector<cv::Mat>& images,
                  const std::optional<Truth>& truth, bool overwrite);

}  // namespace cadinspect
