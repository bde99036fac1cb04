// Reading archives through libarchive: SCARED's per-frame `.tar.gz` files and the zip container
// of EndoSLAM's `.xlsx` workbooks. A `.tar.gz` cannot be seeked, so entries are read in archive
// order, one at a time (a SCARED scene_points archive holds gigabytes). Errors name the archive
// and, when there is one, the entry.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>

namespace bodyslam::datasets {

class ArchiveReader {
 public:
  // Opens any format and compression libarchive reads (tar, gzip, zip, ...). Error naming the
  // path when it is missing or not an archive.
  explicit ArchiveReader(const std::filesystem::path& path);
  ~ArchiveReader();
  ArchiveReader(const ArchiveReader&) = delete;
  ArchiveReader& operator=(const ArchiveReader&) = delete;

  // Advances to the next regular-file entry (folders and links are skipped); false at the end.
  bool Next();
  // The current entry's path inside the archive (e.g. `frame_data000003.json`).
  const std::string& name() const { return name_; }
  // The current entry's bytes. Call at most once per entry. Error naming archive and entry.
  std::string ReadData();
  const std::filesystem::path& path() const { return path_; }

 private:
  struct Handle;
  std::filesystem::path path_;
  std::unique_ptr<Handle> handle_;
  std::string name_;
};

// The bytes of every entry of `path` for which `wanted(name)` is true, keyed by entry name.
std::map<std::string, std::string> ReadArchiveEntries(
    const std::filesystem::path& path, const std::function<bool(const std::string&)>& wanted);

}  // namespace bodyslam::datasets
