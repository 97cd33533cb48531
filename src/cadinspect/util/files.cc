#include "cadinspect/util/files.h"

#include <fstream>
#include <random>
#include <sstream>

#include "cadinspect/util/error.h"

namespace cadinspect {

namespace fs = std::filesystem;

std::string ReadFileToString(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), "", "cannot open the file for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(path.string(), "", "read error");
  return buffer.str();
}

void WriteFileAtomically(const fs::path& path, std::string_view bytes) {
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw RuntimeError(folder.string() + ": cannot create folder: " + ec.message());
  std::random_device device;
  const fs::path temporary =
      folder / ("." + path.filename().string() + ".tmp" + std::to_string(device()));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw RuntimeError(temporary.string() + ": cannot open for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      fs::remove(temporary, ec);
      throw RuntimeError(path.string() + ": write failed");
    }
  }
  fs::rename(temporary, path, ec);
  if (ec) {
    fs::remove(temporary, ec);
    throw RuntimeError(path.string() + ": cannot move the written file into place");
  }
}

fs::path ResolveInside(const fs::path& root, const std::string& relative,
                       const std::string& json_file, const std::string& key) {
  if (relative.empty()) throw InputError(json_file, key, "expected a non-empty relative path");
  const fs::path given(relative);
  if (given.is_absolute() || relative.front() == '/' || relative.front() == '\\')
    throw InputError(json_file, key,
                     "expected a path relative to the dataset folder, got absolute '" +
                         relative + "'");
  for (const auto& element : given) {
    if (element == "..")
      throw InputError(json_file, key, "path '" + relative + "' leaves the dataset folder");
  }
  return root / given.lexically_normal();
}

void CheckOutputFolder(const fs::path& folder, bool overwrite) {
  std::error_code ec;
  if (!fs::exists(folder, ec)) return;
  if (!fs::is_directory(folder, ec)) throw InputError(folder.string(), "", "exists and is not a folder");
  if (!fs::is_empty(folder, ec) && !overwrite)
    throw InputError(folder.string(), "", "folder exists and is not empty; pass --overwrite to replace its files");
}

void PrepareOutputFolder(const fs::path& folder, bool overwrite) {
  CheckOutputFolder(folder, overwrite);
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw RuntimeError(folder.string() + ": cannot create folder: " + ec.message());
}

void WriteFolderAtomically(const fs::path& folder, bool overwrite, const std::function<void(const fs::path&)>& write) {
  CheckOutputFolder(folder, overwrite);
  std::error_code ec;
  const fs::path absolute = fs::absolute(folder).lexically_normal();
  const fs::path parent = absolute.parent_path();
  fs::create_directories(parent, ec);
  std::random_device device;
  const fs::path staging = parent / ("." + absolute.filename().string() + ".writing" + std::to_string(device()));
  fs::create_directories(staging, ec);
  if (ec) throw RuntimeError(staging.string() + ": cannot create folder: " + ec.message());
  try {
    write(staging);
    if (fs::exists(absolute, ec)) fs::remove_all(absolute, ec);
    fs::rename(staging, absolute, ec);
    if (ec) throw RuntimeError(absolute.string() + ": cannot move the folder into place: " + ec.message());
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
}

}  // namespace cadinspect
