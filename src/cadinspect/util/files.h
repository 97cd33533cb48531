// File helpers: reading whole files, writing atomically (temporary file + rename in
// the same folder, so a reader never sees half a file), and keeping paths inside a
// dataset folder.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace cadinspect {

// Reads a whole file; InputError naming the file when it cannot be read.
std::string ReadFileToString(const std::filesystem::path& path);

// Writes bytes to path atomically. RuntimeError naming the file on failure.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

// Resolves a path found in a JSON file (relative to that file's folder) and checks it
// stays inside root. InputError(json_file, key, ...) for absolute paths, paths with
// "..", or empty paths.
std::filesystem::path ResolveInside(const std::filesystem::path& root,
                                    const std::string& relative, const std::string& json_file,
                                    const std::string& key);

// An existing output folder must be empty unless overwrite: InputError otherwise (also
// when the path is a file).
void CheckOutputFolder(const std::filesystem::path& folder, bool overwrite);

// Makes an output folder. If it exists and is not empty, it is an InputError unless
// overwrite is true: nothing the user gave is overwritten without asking.
void PrepareOutputFolder(const std::filesystem::path& folder, bool overwrite);

// Writes a whole folder atomically: `write` fills a temporary sibling folder, which then
// replaces `folder` (refused as CheckOutputFolder refuses, before anything is written).
// The temporary folder is removed if `write` throws.
void WriteFolderAtomically(const std::filesystem::path& folder, bool overwrite,
                           const std::function<void(const std::filesystem::path& staging)>& write);

}  // namespace cadinspect
