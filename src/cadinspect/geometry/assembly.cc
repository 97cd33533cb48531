#include "cadinspect/geometry/assembly.h"

#include <cctype>

#include "cadinspect/util/check.h"

namespace cadinspect {

int Assembly::FindPart(const std::string& part_name) const {
  for (std::size_t i = 0; i < parts.size(); ++i)
    if (parts[i].name == part_name) return static_cast<int>(i);
  return -1;
}

const Part& Assembly::GetPart(const std::string& part_name) const {
  const int index = FindPart(part_name);
  CADINSPECT_CHECK_GE(index, 0) << "no part named '" << part_name << "'";
  return parts[static_cast<std::size_t>(index)];
}

void Assembly::AddPart(Part part) {
  CADINSPECT_CHECK(IsValidPartName(part.name)) << "invalid part name '" << part.name << "'";
  CADINSPECT_CHECK(FindPart(part.name) < 0) << "duplicate part name '" << part.name << "'";
  CADINSPECT_CHECK(part.mesh != nullptr && !part.mesh->empty()) << "part '" << part.name
                                                                 << "' has no mesh";
  parts.push_back(std::move(part));
}

Eigen::AlignedBox3d Assembly::WorldBoundingBox() const {
  Eigen::AlignedBox3d box;
  box.setEmpty();
  for (const auto& part : parts) {
    const auto& local = part.mesh->bounding_box();
    for (int corner = 0; corner < 8; ++corner) {
      box.extend(part.world_from_part *
                 local.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)));
    }
  }
  return box;
}

std::size_t Assembly::TriangleCount() const {
  std::size_t count = 0;
  for (const auto& part : parts) count += part.mesh->triangle_count();
  return count;
}

std::vector<int> Assembly::InspectedPartIndices() const {
  std::vector<int> indices;
  for (std::size_t i = 0; i < parts.size(); ++i)
    if (parts[i].inspect) indices.push_back(static_cast<int>(i));
  return indices;
}

bool IsValidPartName(const std::string& name) {
  if (name.empty()) return false;
  for (unsigned char c : name) {
    if (!(std::isalnum(c) || c == '_' || c == '-' || c == '.')) return false;
  }
  return true;
}

std::string SanitizePartName(const std::string& name) {
  std::string out;
  for (unsigned char c : name) out += (std::isalnum(c) || c == '_' || c == '-' || c == '.') ? static_cast<char>(c) : '_';
  return out.empty() ? std::string("part") : out;
}

}  // namespace cadinspect
