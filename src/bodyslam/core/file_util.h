// File helpers that never leave a partial output looking complete.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace bodyslam {

// Writes a file atomically: `write` fills a temporary file in the same folder, which is flushed,
// fsync'ed and renamed over `path` only when `write` returned without throwing. On any failure the
// temporary is removed, the previous `path` (if any) is untouched, and Error names the path.
void WriteFileAtomic(const std::filesystem::path& path,
                     const std::function<void(std::ostream&)>& write);
void WriteFileAtomic(const std::filesystem::path& path, const std::string& contents);

// Whole file as bytes; Error naming the path when it cannot be read.
std::string ReadFileToString(const std::filesystem::path& path);

// Creates `dir` (and parents); Error naming the path on failure.
void EnsureDirectory(const std::filesystem::path& dir);

}  // namespace bodyslam
