#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/dataset.h"

namespace cadinspect::app {
namespace {

void PrintAssembly(const Assembly& assembly) {
  const auto box = assembly.WorldBoundingBox();
  std::cout << "assembly " << assembly.name << ": " << assembly.parts.size() << " parts, "
            << assembly.InspectedPartIndices().size() << " inspected, " << assembly.TriangleCount()
            << " triangles\n";
  std::cout << std::fixed << std::setprecision(2) << "  world bounds (mm): min " << box.min().transpose()
            << "  max " << box.max().transpose() << "\n";
  std::cout << "  " << std::left << std::setw(28) << "part" << std::setw(9) << "inspect" << std::setw(11)
            << "triangles" << std::setw(12) << "area mm2" << "position (mm)\n";
  for (const Part& part : assembly.parts) {
    std::string name = part.name;
    for (const auto& level : part.tree_path) name = level + "/" + name;
    std::cout << "  " << std::setw(28) << name << std::setw(9) << (part.inspect ? "yes" : "no")
              << std::setw(11) << part.mesh->triangle_count() << std::setw(12) << part.mesh->area()
              << part.world_from_part.translation().transpose() << "\n";
  }
}

}  // namespace

Action RegisterInfo(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  app.add_option("path", *path, "assembly.json, a STEP or mesh file, or a dataset folder")->required();
  return [path]() {
    const std::filesystem::path input(*path);
    if (std::filesystem::is_directory(input) && std::filesystem::exists(input / "views.json")) {
      DatasetReadOptions options;
      options.read_truth = true;
      const Dataset dataset = ReadDataset(input, options);
      std::cout << "dataset " << input.string() << "\n";
      PrintAssembly(dataset.assembly);
      std::cout << "  cameras: " << dataset.views.cameras.size() << "\n";
      for (const auto& [name, camera] : dataset.views.cameras)
        std::cout << "    " << name << ": " << ToString(camera.model()) << " " << camera.width() << "x"
                  << camera.height() << " fx " << camera.fx() << " fy " << camera.fy() << "\n";
      std::cout << "  views: " << dataset.views.views.size() << "\n";
      for (const View& view : dataset.views.views) {
        const Eigen::Vector3d eye = view.cam_from_world.Inverse().translation();
        std::cout << "    " << view.id << " (" << view.camera << ") " << view.image << "  camera at "
                  << eye.transpose() << "\n";
      }
      if (dataset.truth) {
        std::cout << "  truth: " << dataset.truth->parts.size() << " parts\n";
        for (const auto& [name, part] : dataset.truth->parts)
          std::cout << "    " << name << ": " << ToString(part.state)
                    << (part.note.empty() ? "" : " (" + part.note + ")") << "\n";
      }
      return 0;
    }
    PrintAssembly(ReadAnyAssembly(input));
    return 0;
  };
}

}  // namespace cadinspect::app
