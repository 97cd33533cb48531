// result.json (FORMATS.md, "cadinspect.result/1") of an assembly inspection.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kResultFormat = "cadinspect.result/1";

Json ResultToJson(const AssemblyInspectionResult& result, const AssemblyInspectionOptions& options);

// The decisions of a result.json, by part name (for evaluation). InputError for a
// malformed file.
std::map<std::string, Decision> ReadResultDecisions(const std::filesystem::path& path);

}  // namespace cadinspect
