#include "bodyslam/datasets/archive.h"

#include <archive.h>
#include <archive_entry.h>

#include "bodyslam/core/error.h"

namespace bodyslam::datasets {

namespace fs = std::filesystem;

struct ArchiveReader::Handle {
  struct archive* a = nullptr;
  ~Handle() {
    if (a) archive_read_free(a);
  }
};

namespace {
// Block size for archive_read_open_filename (libarchive's own examples use 10240).
constexpr size_t kReadBlockBytes = 1 << 16;

std::string ArchiveMessage(struct archive* a) {
  const char* s = archive_error_string(a);
  return s ? s : "unknown libarchive error";
}
}  // namespace

ArchiveReader::ArchiveReader(const fs::path& path) : path_(path), handle_(new Handle) {
  if (!fs::is_regular_file(path)) throw Error(Str(path.string(), ": archive not found"));
  handle_->a = archive_read_new();
  if (!handle_->a) throw Error(Str(path.string(), ": cannot allocate an archive reader"));
  archive_read_support_filter_all(handle_->a);
  archive_read_support_format_all(handle_->a);  // includes zip (seekable and streamable)
  if (archive_read_open_filename(handle_->a, path.c_str(), kReadBlockBytes) != ARCHIVE_OK) {
    throw Error(Str(path.string(), ": cannot open the archive: ", ArchiveMessage(handle_->a)));
  }
}

ArchiveReader::~ArchiveReader() = default;

bool ArchiveReader::Next() {
  struct archive_entry* entry = nullptr;
  while (true) {
    const int r = archive_read_next_header(handle_->a, &entry);
    if (r == ARCHIVE_EOF) {
      name_.clear();
      return false;
    }
    if (r != ARCHIVE_OK && r != ARCHIVE_WARN) {
      throw Error(Str(path_.string(), ": corrupt archive after entry '", name_,
                      "': ", ArchiveMessage(handle_->a)));
    }
    if (archive_entry_filetype(entry) != AE_IFREG) continue;
    const char* n = archive_entry_pathname(entry);
    name_ = n ? n : "";
    return true;
  }
}

std::string ArchiveReader::ReadData() {
  std::string data;
  char buf[kReadBlockBytes];
  while (true) {
    const la_ssize_t n = archive_read_data(handle_->a, buf, sizeof(buf));
    if (n < 0) {
      throw Error(
          Str(path_.string(), ": cannot read entry '", name_, "': ", ArchiveMessage(handle_->a)));
    }
    if (n == 0) break;
    data.append(buf, static_cast<size_t>(n));
  }
  return data;
}

std::map<std::string, std::string> ReadArchiveEntries(
    const fs::path& path, const std::function<bool(const std::string&)>& wanted) {
  std::map<std::string, std::string> out;
  ArchiveReader reader(path);
  while (reader.Next()) {
    if (wanted(reader.name())) out[reader.name()] = reader.ReadData();
  }
  return out;
}

}  // namespace bodyslam::datasets
