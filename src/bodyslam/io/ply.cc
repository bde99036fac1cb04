#include "bodyslam/io/ply.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"

namespace bodyslam::io {
namespace {

bool HostIsLittleEndian() {
  const uint16_t probe = 1;
  uint8_t first;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

template <typename T>
void AppendBinary(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if (!HostIsLittleEndian()) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

void AppendFloat(std::string& out, float v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.9g", static_cast<double>(v));  // 9 digits round-trip a float
  out += buf;
}

// PLY scalar types and their sizes.
const std::map<std::string, int>& ScalarSizes() {
  static const std::map<std::string, int> sizes = {
      {"char", 1},   {"int8", 1},    {"uchar", 1},  {"uint8", 1},  {"short", 2}, {"int16", 2},
      {"ushort", 2}, {"uint16", 2},  {"int", 4},    {"int32", 4},  {"uint", 4},  {"uint32", 4},
      {"float", 4},  {"float32", 4}, {"double", 8}, {"float64", 8}};
  return sizes;
}

struct Property {
  std::string name, type;  // scalar type, or the item type of a list
  std::string count_type;  // non-empty for a list
};

struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Property> properties;
};

// Reads one scalar of `type` as double from binary little-endian data or ASCII tokens.
class Cursor {
 public:
  Cursor(const std::string& data, size_t pos, bool binary, std::string name)
      : data_(data), pos_(pos), binary_(binary), name_(std::move(name)) {
    if (!binary_) ascii_.str(data_.substr(pos_));
  }

  double Read(const std::string& type) {
    if (!binary_) {
      double v;
      if (!(ascii_ >> v)) throw Error(Str(name_, ": truncated or malformed ASCII PLY data"));
      return v;
    }
    const int size = ScalarSizes().at(type);
    if (pos_ + size > data_.size()) throw Error(Str(name_, ": truncated binary PLY data"));
    char bytes[8];
    std::memcpy(bytes, data_.data() + pos_, size);
    if (!HostIsLittleEndian()) std::reverse(bytes, bytes + size);
    pos_ += size;
    const std::string& t = type;
    if (t == "char" || t == "int8") return Get<int8_t>(bytes);
    if (t == "uchar" || t == "uint8") return Get<uint8_t>(bytes);
    if (t == "short" || t == "int16") return Get<int16_t>(bytes);
    if (t == "ushort" || t == "uint16") return Get<uint16_t>(bytes);
    if (t == "int" || t == "int32") return Get<int32_t>(bytes);
    if (t == "uint" || t == "uint32") return Get<uint32_t>(bytes);
    if (t == "float" || t == "float32") return Get<float>(bytes);
    return Get<double>(bytes);
  }

 private:
  template <typename T>
  static double Get(const char* bytes) {
    T v;
    std::memcpy(&v, bytes, sizeof(T));
    return static_cast<double>(v);
  }
  const std::string& data_;
  size_t pos_;
  bool binary_;
  std::string name_;
  std::istringstream ascii_;
};

}  // namespace

void WritePly(const std::filesystem::path& path, const Mesh& mesh, PlyFormat format) {
  const size_t n = mesh.vertices.size();
  const bool normals = !mesh.normals.empty();
  const bool colors = !mesh.colors.empty();
  if (normals && mesh.normals.size() != n) {
    throw Error(
        Str(path.string(), ": mesh has ", mesh.normals.size(), " normals for ", n, " vertices"));
  }
  if (colors && mesh.colors.size() != n) {
    throw Error(
        Str(path.string(), ": mesh has ", mesh.colors.size(), " colours for ", n, " vertices"));
  }
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    if (t.minCoeff() < 0 || static_cast<size_t>(t.maxCoeff()) >= n) {
      throw Error(Str(path.string(), ": triangle ", i, " has a vertex index out of range (", n,
                      " vertices)"));
    }
  }
  const bool binary = format == PlyFormat::kBinary;
  std::string out = "ply\n";
  out += binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += "comment written by bodyslam\n";
  out += Str("element vertex ", n, "\n");
  out += "property float x\nproperty float y\nproperty float z\n";
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!mesh.triangles.empty()) {
    out += Str("element face ", mesh.triangles.size(), "\n");
    out += "property list uchar int vertex_indices\n";
  }
  out += "end_header\n";
  // Streamed through a 1 MiB buffer: a map of millions of vertices is not held twice in memory.
  constexpr size_t kFlushBytes = size_t{1} << 20;
  WriteFileAtomic(path, [&](std::ostream& os) {
    const auto flush = [&](bool always) {
      if (always || out.size() >= kFlushBytes) {
        os.write(out.data(), static_cast<std::streamsize>(out.size()));
        out.clear();
      }
    };
    for (size_t i = 0; i < n; ++i) {
      if (binary) {
        for (int k = 0; k < 3; ++k) AppendBinary<float>(out, mesh.vertices[i][k]);
        if (normals)
          for (int k = 0; k < 3; ++k) AppendBinary<float>(out, mesh.normals[i][k]);
        if (colors)
          for (int k = 0; k < 3; ++k) AppendBinary<uint8_t>(out, mesh.colors[i][k]);
      } else {
        for (int k = 0; k < 3; ++k) {
          if (k) out += ' ';
          AppendFloat(out, mesh.vertices[i][k]);
        }
        if (normals)
          for (int k = 0; k < 3; ++k) {
            out += ' ';
            AppendFloat(out, mesh.normals[i][k]);
          }
        if (colors)
          for (int k = 0; k < 3; ++k) out += Str(' ', static_cast<int>(mesh.colors[i][k]));
        out += '\n';
      }
      flush(false);
    }
    for (const Eigen::Vector3i& t : mesh.triangles) {
      if (binary) {
        AppendBinary<uint8_t>(out, 3);
        for (int k = 0; k < 3; ++k) AppendBinary<int32_t>(out, t[k]);
      } else {
        out += Str("3 ", t[0], ' ', t[1], ' ', t[2], '\n');
      }
      flush(false);
    }
    flush(true);
  });
}

Mesh ReadPly(const std::filesystem::path& path) {
  const std::string name = path.string();
  const std::string data = ReadFileToString(path);
  // Header.
  size_t pos = 0;
  const auto next_line = [&]() -> std::string {
    const size_t end = data.find('\n', pos);
    if (end == std::string::npos) throw Error(Str(name, ": PLY header is not terminated"));
    std::string line = data.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  };
  if (next_line() != "ply") throw Error(Str(name, ": not a PLY file (no 'ply' magic)"));
  bool binary = false;
  std::vector<Element> elements;
  int line_no = 1;
  for (;;) {
    const std::string line = next_line();
    ++line_no;
    std::istringstream in(line);
    std::string word;
    in >> word;
    if (word == "end_header") break;
    if (word == "comment" || word == "obj_info" || word.empty()) continue;
    if (word == "format") {
      std::string fmt;
      in >> fmt;
      if (fmt == "binary_little_endian")
        binary = true;
      else if (fmt == "ascii")
        binary = false;
      else
        throw Error(Str(name, ":", line_no, ": unsupported PLY format '", fmt, "'"));
    } else if (word == "element") {
      Element e;
      if (!(in >> e.name >> e.count))
        throw Error(Str(name, ":", line_no, ": malformed element line"));
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw Error(Str(name, ":", line_no, ": property before any element"));
      Property p;
      std::string type;
      in >> type;
      if (type == "list") {
        in >> p.count_type >> p.type >> p.name;
        if (!ScalarSizes().count(p.count_type)) {
          throw Error(Str(name, ":", line_no, ": unknown PLY type '", p.count_type, "'"));
        }
      } else {
        p.type = type;
        in >> p.name;
      }
      if (!ScalarSizes().count(p.type) || p.name.empty()) {
        throw Error(Str(name, ":", line_no, ": malformed property line '", line, "'"));
      }
      elements.back().properties.push_back(p);
    } else {
      throw Error(Str(name, ":", line_no, ": unexpected PLY header line '", line, "'"));
    }
  }

  Mesh mesh;
  Cursor cursor(data, pos, binary, name);
  for (const Element& e : elements) {
    std::map<std::string, int> index;
    for (size_t k = 0; k < e.properties.size(); ++k)
      index[e.properties[k].name] = static_cast<int>(k);
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    const bool has_normals =
        is_vertex && index.count("nx") && index.count("ny") && index.count("nz");
    const bool has_colors =
        is_vertex && index.count("red") && index.count("green") && index.count("blue");
    if (is_vertex && !(index.count("x") && index.count("y") && index.count("z"))) {
      throw Error(Str(name, ": vertex element lacks x, y or z"));
    }
    std::vector<double> values(e.properties.size());
    for (size_t i = 0; i < e.count; ++i) {
      std::vector<int> face;
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const Property& p = e.properties[k];
        if (p.count_type.empty()) {
          values[k] = cursor.Read(p.type);
          continue;
        }
        const double count = cursor.Read(p.count_type);
        if (count < 0) throw Error(Str(name, ": negative list length in element ", e.name));
        for (int j = 0; j < static_cast<int>(count); ++j) {
          const double v = cursor.Read(p.type);
          if (is_face && (p.name == "vertex_indices" || p.name == "vertex_index")) {
            face.push_back(static_cast<int>(v));
          }
        }
      }
      if (is_vertex) {
        mesh.vertices.emplace_back(values[index["x"]], values[index["y"]], values[index["z"]]);
        if (has_normals) {
          mesh.normals.emplace_back(values[index["nx"]], values[index["ny"]], values[index["nz"]]);
        }
        if (has_colors) {
          mesh.colors.emplace_back(static_cast<uint8_t>(values[index["red"]]),
                                   static_cast<uint8_t>(values[index["green"]]),
                                   static_cast<uint8_t>(values[index["blue"]]));
        }
      } else if (is_face) {
        // Polygons are fanned into triangles.
        for (size_t j = 2; j < face.size(); ++j) {
          mesh.triangles.emplace_back(face[0], face[j - 1], face[j]);
        }
      }
    }
  }
  for (const Eigen::Vector3i& t : mesh.triangles) {
    if (t.minCoeff() < 0 || static_cast<size_t>(t.maxCoeff()) >= mesh.vertices.size()) {
      throw Error(Str(name, ": face with a vertex index out of range"));
    }
  }
  return mesh;
}

}  // namespace bodyslam::io
