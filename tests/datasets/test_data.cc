#include "test_data.h"

#include <archive.h>
#include <archive_entry.h>

#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace bodyslam::testing {

namespace fs = std::filesystem;

void WriteArchive(const fs::path& path, const ArchiveEntries& entries, bool zip) {
  struct archive* a = archive_write_new();
  if (zip) {
    archive_write_set_format_zip(a);
  } else {
    archive_write_add_filter_gzip(a);
    archive_write_set_format_pax_restricted(a);
  }
  fs::create_directories(path.parent_path());
  if (archive_write_open_filename(a, path.c_str()) != ARCHIVE_OK) {
    throw std::runtime_error("cannot write " + path.string());
  }
  for (const auto& [name, bytes] : entries) {
    struct archive_entry* e = archive_entry_new();
    archive_entry_set_pathname(e, name.c_str());
    archive_entry_set_size(e, static_cast<la_int64_t>(bytes.size()));
    archive_entry_set_filetype(e, AE_IFREG);
    archive_entry_set_perm(e, 0644);
    archive_write_header(a, e);
    archive_write_data(a, bytes.data(), bytes.size());
    archive_entry_free(e);
  }
  archive_write_close(a);
  archive_write_free(a);
}

namespace {
void Put16(std::string& s, uint16_t v) { s.append(reinterpret_cast<const char*>(&v), 2); }
void Put32(std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); }
}  // namespace

std::string Float3Tiff(const cv::Mat& xyz) {
  CV_Assert(xyz.type() == CV_32FC3);
  const uint32_t w = static_cast<uint32_t>(xyz.cols), h = static_cast<uint32_t>(xyz.rows);
  const uint16_t entries = 11;
  const uint32_t ifd = 8, ifd_size = 2 + 12 * entries + 4;
  const uint32_t bits_at = ifd + ifd_size, format_at = bits_at + 6, data_at = format_at + 6;
  std::string t = "II";
  Put16(t, 42);
  Put32(t, ifd);
  Put16(t, entries);
  auto entry = [&](uint16_t tag, uint16_t type, uint32_t count, uint32_t value) {
    Put16(t, tag);
    Put16(t, type);
    Put32(t, count);
    Put32(t, value);  // SHORT values sit in the low bytes (little-endian)
  };
  const uint16_t kShort = 3, kLong = 4;
  entry(256, kLong, 1, w);           // ImageWidth
  entry(257, kLong, 1, h);           // ImageLength
  entry(258, kShort, 3, bits_at);    // BitsPerSample 32 32 32
  entry(259, kShort, 1, 1);          // Compression: none
  entry(262, kShort, 1, 2);          // Photometric: RGB
  entry(273, kLong, 1, data_at);     // StripOffsets
  entry(277, kShort, 1, 3);          // SamplesPerPixel
  entry(278, kLong, 1, h);           // RowsPerStrip
  entry(279, kLong, 1, w * h * 12);  // StripByteCounts
  entry(284, kShort, 1, 1);          // PlanarConfiguration: contiguous
  entry(339, kShort, 3, format_at);  // SampleFormat: IEEE float
  Put32(t, 0);                       // no next IFD
  for (int i = 0; i < 3; ++i) Put16(t, 32);
  for (int i = 0; i < 3; ++i) Put16(t, 3);
  for (uint32_t r = 0; r < h; ++r) {
    t.append(reinterpret_cast<const char*>(xyz.ptr<cv::Vec3f>(static_cast<int>(r))), w * 12);
  }
  return t;
}

std::string Encode(const std::string& ext, const cv::Mat& image) {
  std::vector<uchar> buf;
  if (!cv::imencode(ext, image, buf)) throw std::runtime_error("cannot encode " + ext);
  return std::string(buf.begin(), buf.end());
}

void WriteText(const fs::path& path, const std::string& text) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

void WriteXlsx(const fs::path& path, const std::string& rows_xml,
               const std::vector<std::string>& shared) {
  const std::string ns = "http://schemas.openxmlformats.org/spreadsheetml/2006/main";
  const std::string rel = "http://schemas.openxmlformats.org/officeDocument/2006/relationships";
  std::string sst = "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"yes\"?>\n<sst xmlns=\"" +
                    ns + "\" count=\"" + std::to_string(shared.size()) + "\">";
  for (const auto& s : shared) sst += "<si><t>" + s + "</t></si>";
  sst += "</sst>";
  ArchiveEntries parts = {
      {"[Content_Types].xml",
       "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Types xmlns=\"http://schemas.openxmlformats.org/"
       "package/2006/content-types\"><Default Extension=\"rels\" ContentType=\"application/"
       "vnd.openxmlformats-package.relationships+xml\"/><Default Extension=\"xml\" "
       "ContentType=\"application/xml\"/></Types>"},
      {"_rels/.rels",
       "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Relationships xmlns=\"http://"
       "schemas.openxmlformats.org/package/2006/relationships\"><Relationship Id=\"rId1\" "
       "Type=\"" +
           rel + "/officeDocument\" Target=\"xl/workbook.xml\"/></Relationships>"},
      // The sheet is deliberately not called sheet1.xml: the reader must follow the relationship.
      {"xl/workbook.xml",
       "<?xml version=\"1.0\" encoding=\"UTF-8\"?><workbook xmlns=\"" + ns + "\" xmlns:r=\"" + rel +
           "\"><sheets><sheet name=\"Poses\" sheetId=\"1\" r:id=\"rId7\"/></sheets></workbook>"},
      {"xl/_rels/workbook.xml.rels",
       "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Relationships xmlns=\"http://"
       "schemas.openxmlformats.org/package/2006/relationships\"><Relationship Id=\"rId3\" Type=\"" +
           rel +
           "/sharedStrings\" Target=\"sharedStrings.xml\"/><Relationship Id=\"rId7\" Type=\"" +
           rel + "/worksheet\" Target=\"worksheets/poses_sheet.xml\"/></Relationships>"},
      {"xl/sharedStrings.xml", sst},
      {"xl/worksheets/poses_sheet.xml",
       "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"yes\"?>\n<worksheet xmlns=\"" + ns +
           "\"><dimension ref=\"A1\"/><sheetData>" + rows_xml + "</sheetData></worksheet>"},
  };
  WriteArchive(path, parts, /*zip=*/true);
}

std::vector<geometry::Pose3> Motion(int n) {
  std::vector<geometry::Pose3> poses;
  for (int i = 0; i < n; ++i) {
    const double s = 0.1 * i;
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.03 * i + 0.2, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(-0.02 * i + 0.1, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(0.05 * i - 0.3, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    poses.push_back(geometry::MakePose(
        R, Eigen::Vector3d(0.003 * i + 0.01, -0.002 * std::sin(s) + 0.02, 0.004 * i - 0.03)));
  }
  return poses;
}

cv::Mat Pattern(int width, int height, int frame) {
  cv::Mat img(height, width, CV_8UC3);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      img.at<cv::Vec3b>(v, u) =
          cv::Vec3b(static_cast<uchar>(40 + 4 * u + 10 * frame), static_cast<uchar>(30 + 5 * v),
                    static_cast<uchar>(200 - 3 * u - 2 * v));
    }
  }
  return img;
}

}  // namespace bodyslam::testing
