#include "bodyslam/core/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "bodyslam/core/file_util.h"

namespace bodyslam {
namespace fs = std::filesystem;

struct ConfigSource::Impl {
  YAML::Node root{YAML::NodeType::Map};
  fs::path file;     // empty unless FromFile
  std::string name;  // used in messages when there is no file
  // Full key path -> the `--set` assignment that last set it (or set a parent of it).
  std::map<std::string, std::string> overrides;

  // Where the value at `key` came from: "--set k=v", "file:line" or "".
  std::string Where(const std::string& key, const YAML::Node* node) const {
    for (const auto& [path, assignment] : overrides) {
      if (key == path || key.rfind(path + ".", 0) == 0) return "--set " + assignment;
    }
    // An unknown section created by an override (`--set lose.lambda2=1` -> key `lose`).
    for (const auto& [path, assignment] : overrides) {
      if (path.rfind(key + ".", 0) == 0) return "--set " + assignment;
    }
    const std::string source = file.empty() ? name : file.string();
    if (node && node->IsDefined() && node->Mark().line >= 0 && !source.empty())
      return Str(source, ":", node->Mark().line + 1);
    return source;
  }
  bool FromOverride(const std::string& key) const {
    for (const auto& [path, assignment] : overrides)
      if (key == path || key.rfind(path + ".", 0) == 0) return true;
    return false;
  }
};

ConfigSource::ConfigSource() : impl_(std::make_unique<Impl>()) {}
ConfigSource::~ConfigSource() = default;
ConfigSource::ConfigSource(ConfigSource&&) noexcept = default;
ConfigSource& ConfigSource::operator=(ConfigSource&&) noexcept = default;
const fs::path& ConfigSource::file() const { return impl_->file; }

namespace {

YAML::Node ParseYaml(const std::string& text, const std::string& name) {
  try {
    YAML::Node node = YAML::Load(text);
    if (node.IsNull()) return YAML::Node(YAML::NodeType::Map);
    if (!node.IsMap())
      throw UsageError(Str(name, ": a config must be a YAML mapping of keys to values"));
    return node;
  } catch (const YAML::ParserException& e) {
    throw UsageError(
        Str(name, ":", e.mark.line + 1, ":", e.mark.column + 1, ": YAML syntax error: ", e.msg));
  }
}

bool ValidKeySegment(const std::string& s) {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

std::vector<std::string> SplitKey(const std::string& key) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(key);
  while (std::getline(in, part, '.')) parts.push_back(part);
  if (!key.empty() && key.back() == '.') parts.push_back("");
  return parts;
}

std::string Join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

std::string Describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Null:
      return "an empty value";
    case YAML::NodeType::Scalar:
      return "'" + node.Scalar() + "'";
    default:
      return "nothing";
  }
}

// Levenshtein distance, for "did you mean" suggestions on unknown keys.
size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// ---------------------------------------------------------------------------------------------
// Reading: walks the Options tree and the YAML tree side by side.
// ---------------------------------------------------------------------------------------------
class Reader : public OptionVisitor {
 public:
  explicit Reader(const ConfigSource::Impl& source) : source_(source) {
    stack_.push_back({source.root, ""});
  }

  void Field(const char* key, bool& value, const char* doc) override {
    Scalar(key, value, "true or false");
  }
  void Field(const char* key, int& value, const char* doc) override { Integer(key, value); }
  void Field(const char* key, int64_t& value, const char* doc) override { Integer(key, value); }
  void Field(const char* key, float& value, const char* doc) override {
    double v = value;
    Real(key, v);
    value = static_cast<float>(v);
  }
  void Field(const char* key, double& value, const char* doc) override { Real(key, value); }
  void Field(const char* key, std::string& value, const char* doc) override {
    if (auto node = Child(key)) value = AsString(*node, Join(Prefix(), key));
  }
  void Field(const char* key, fs::path& value, const char* doc) override {
    if (auto node = Child(key)) {
      const std::string full = Join(Prefix(), key);
      value = Resolve(AsString(*node, full), full);
    }
  }
  void Field(const char* key, std::vector<int>& value, const char* doc) override {
    List(key, value, [&](const YAML::Node& n, const std::string& k) {
      int64_t v = 0;
      ParseInteger(n, k, v);
      if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
        throw ConfigError(k, "integer out of range", source_.Where(k, &n));
      return static_cast<int>(v);
    });
  }
  void Field(const char* key, std::vector<double>& value, const char* doc) override {
    List(key, value, [&](const YAML::Node& n, const std::string& k) {
      double v = 0;
      ParseReal(n, k, v);
      return v;
    });
  }
  void Field(const char* key, std::vector<std::string>& value, const char* doc) override {
    List(key, value, [&](const YAML::Node& n, const std::string& k) { return AsString(n, k); });
  }
  void Field(const char* key, std::vector<fs::path>& value, const char* doc) override {
    List(key, value, [&](const YAML::Node& n, const std::string& k) {
      return Resolve(AsString(n, k), Join(Prefix(), key));
    });
  }
  void Choice(const char* key, std::string& value, const std::vector<const char*>& allowed,
              const char* doc) override {
    auto node = Child(key);
    if (!node) return;
    const std::string full = Join(Prefix(), key);
    const std::string v = AsString(*node, full);
    std::string options;
    for (const char* a : allowed) {
      if (v == a) {
        value = v;
        return;
      }
      options += std::string(options.empty() ? "" : "|") + a;
    }
    throw ConfigError(full, Str("must be one of ", options, ", got '", v, "'"),
                      source_.Where(full, &*node));
  }

  void Retired(const char* key, const char* what_now) override {
    auto node = Child(key);
    if (!node) return;
    const std::string full = Join(Prefix(), key);
    throw ConfigError(full, Str("is no longer an option: ", what_now), source_.Where(full, &*node));
  }

  // After the visit: every key in the document must have been claimed by some Options field.
  void CheckUnknownKeys() const { CheckUnknown(source_.root, ""); }

 protected:
  void BeginSection(const char* key, const char* doc) override {
    const std::string full = Join(Prefix(), key);
    known_.insert(full);
    sections_.insert(full);
    YAML::Node child;
    const YAML::Node& parent = stack_.back().node;
    if (parent.IsMap() && parent[key]) {
      child = parent[key];
      if (child.IsNull()) {
        child = YAML::Node(YAML::NodeType::Map);
      } else if (!child.IsMap()) {
        throw ConfigError(full,
                          Str("expected a mapping of keys (a section), got ", Describe(child)),
                          source_.Where(full, &child));
      }
    } else {
      child = YAML::Node(YAML::NodeType::Map);
    }
    stack_.push_back({child, full});
  }
  void EndSection() override { stack_.pop_back(); }

 private:
  struct Frame {
    YAML::Node node;
    std::string prefix;
  };

  const std::string& Prefix() const { return stack_.back().prefix; }

  std::optional<YAML::Node> Child(const char* key) {
    const std::string full = Join(Prefix(), key);
    known_.insert(full);
    const YAML::Node& parent = stack_.back().node;
    if (!parent.IsMap()) return std::nullopt;
    YAML::Node child = parent[key];
    if (!child.IsDefined()) return std::nullopt;
    return child;
  }

  std::string AsString(const YAML::Node& node, const std::string& full) const {
    if (!node.IsScalar())
      throw ConfigError(full, Str("expected a single value, got ", Describe(node)),
                        source_.Where(full, &node));
    return node.Scalar();
  }

  template <typename T>
  void Scalar(const char* key, T& value, const char* expected) {
    auto node = Child(key);
    if (!node) return;
    const std::string full = Join(Prefix(), key);
    if (!node->IsScalar() || !YAML::convert<T>::decode(*node, value))
      throw ConfigError(full, Str("expected ", expected, ", got ", Describe(*node)),
                        source_.Where(full, &*node));
  }

  void ParseInteger(const YAML::Node& node, const std::string& full, int64_t& out) const {
    const std::string text = node.IsScalar() ? node.Scalar() : "";
    int64_t v = 0;
    const char* begin = text.data();
    const char* end = text.data() + text.size();
    if (!text.empty() && *begin == '+') ++begin;
    auto [ptr, ec] = std::from_chars(begin, end, v);
    if (!node.IsScalar() || text.empty() || ec != std::errc() || ptr != end)
      throw ConfigError(full, Str("expected an integer, got ", Describe(node)),
                        source_.Where(full, &node));
    out = v;
  }

  template <typename T>
  void Integer(const char* key, T& value) {
    auto node = Child(key);
    if (!node) return;
    const std::string full = Join(Prefix(), key);
    int64_t v = 0;
    ParseInteger(*node, full, v);
    if (v < std::numeric_limits<T>::min() || v > std::numeric_limits<T>::max())
      throw ConfigError(full, "integer out of range", source_.Where(full, &*node));
    value = static_cast<T>(v);
  }

  void ParseReal(const YAML::Node& node, const std::string& full, double& out) const {
    double v = 0;
    if (!node.IsScalar() || !YAML::convert<double>::decode(node, v) || node.Scalar().empty())
      throw ConfigError(full, Str("expected a number, got ", Describe(node)),
                        source_.Where(full, &node));
    out = v;
  }
  void Real(const char* key, double& value) {
    auto node = Child(key);
    if (!node) return;
    ParseReal(*node, Join(Prefix(), key), value);
  }

  template <typename T, typename Parse>
  void List(const char* key, std::vector<T>& value, Parse parse) {
    auto node = Child(key);
    if (!node) return;
    const std::string full = Join(Prefix(), key);
    std::vector<T> out;
    if (node->IsSequence()) {
      for (size_t i = 0; i < node->size(); ++i) {
        const YAML::Node item = (*node)[i];
        out.push_back(parse(item, Str(full, "[", i, "]")));
      }
    } else if (node->IsNull()) {
      // `key:` with nothing: an empty list.
    } else if (node->IsScalar()) {
      out.push_back(parse(*node, full));  // a single value is a one-element list
    } else {
      throw ConfigError(full, Str("expected a list, got ", Describe(*node)),
                        source_.Where(full, &*node));
    }
    value = std::move(out);
  }

  fs::path Resolve(const std::string& text, const std::string& full) const {
    if (text.empty()) return {};
    fs::path p(text);
    if (p.is_absolute()) return p.lexically_normal();
    const bool from_cli = source_.FromOverride(full) || source_.file.empty();
    const fs::path base = from_cli ? fs::current_path() : fs::absolute(source_.file).parent_path();
    return (base / p).lexically_normal();
  }

  void CheckUnknown(const YAML::Node& node, const std::string& prefix) const {
    if (!node.IsMap()) return;
    for (const auto& entry : node) {
      // A complex key (`? [a, b]` or `{[x]: 1}`) is no option name; as<std::string>() would throw
      // yaml-cpp's BadConversion, which is no bodyslam::Error.
      if (!entry.first.IsScalar()) {
        throw ConfigError(prefix.empty() ? "<top level>" : prefix,
                          Str("keys must be plain names, got ", Describe(entry.first), " as a key"),
                          source_.Where(prefix, &entry.first));
      }
      const std::string key = entry.first.Scalar();
      const std::string full = Join(prefix, key);
      if (!known_.count(full)) {
        std::string suggestion;
        size_t best = 3;
        for (const auto& k : known_) {
          const size_t d = EditDistance(k, full);
          if (d < best) {
            best = d;
            suggestion = k;
          }
        }
        throw ConfigError(full,
                          suggestion.empty()
                              ? std::string("unknown key")
                              : Str("unknown key (did you mean '", suggestion, "'?)"),
                          source_.Where(full, &entry.first));
      }
      if (sections_.count(full)) CheckUnknown(entry.second, full);
    }
  }

  const ConfigSource::Impl& source_;
  std::vector<Frame> stack_;
  std::set<std::string> known_;
  std::set<std::string> sections_;
};

// ---------------------------------------------------------------------------------------------
// Writing: YAML text with each field's doc as a comment above it.
// ---------------------------------------------------------------------------------------------
std::string FormatDouble(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buffer[64];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), v);
  std::string s(buffer, ptr);
  // Keep it a float for YAML readers: "1" -> "1.0".
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string QuoteString(const std::string& s) {
  YAML::Emitter out;
  out << YAML::DoubleQuoted << s;
  const std::string quoted = out.c_str();
  // Plain style when it round-trips as the same string scalar.
  if (!s.empty() && s.find_first_of(":#{}[],&*!|>'\"%@`\n") == std::string::npos &&
      s.front() != ' ' && s.back() != ' ' && s.front() != '-' && s.front() != '?') {
    YAML::Node parsed = YAML::Load(s);
    if (parsed.IsScalar() && parsed.Scalar() == s) {
      // Avoid plain scalars that YAML readers would take for bool/null/number.
      static const std::set<std::string> kReserved = {
          "true",  "false", "yes", "no", "on",  "off",  "null", "~",     "True",
          "False", "Yes",   "No",  "On", "Off", "Null", "TRUE", "FALSE", "NULL"};
      double d;
      bool numeric = YAML::convert<double>::decode(parsed, d);
      if (!kReserved.count(s) && !numeric) return s;
    }
  }
  return quoted;
}

class Writer : public OptionVisitor {
 public:
  explicit Writer(bool with_docs) : with_docs_(with_docs) {}
  std::string Text() const { return out_.str(); }

  void Field(const char* key, bool& value, const char* doc) override {
    Line(key, value ? "true" : "false", doc);
  }
  void Field(const char* key, int& value, const char* doc) override {
    Line(key, std::to_string(value), doc);
  }
  void Field(const char* key, int64_t& value, const char* doc) override {
    Line(key, std::to_string(value), doc);
  }
  void Field(const char* key, float& value, const char* doc) override {
    char buffer[64];
    auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
    std::string s(buffer, ptr);
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    Line(key, s, doc);
  }
  void Field(const char* key, double& value, const char* doc) override {
    Line(key, FormatDouble(value), doc);
  }
  void Field(const char* key, std::string& value, const char* doc) override {
    Line(key, QuoteString(value), doc);
  }
  void Field(const char* key, fs::path& value, const char* doc) override {
    Line(key, QuoteString(value.string()), doc);
  }
  void Field(const char* key, std::vector<int>& value, const char* doc) override {
    Line(key, Flow(value, [](int v) { return std::to_string(v); }), doc);
  }
  void Field(const char* key, std::vector<double>& value, const char* doc) override {
    Line(key, Flow(value, FormatDouble), doc);
  }
  void Field(const char* key, std::vector<std::string>& value, const char* doc) override {
    Line(key, Flow(value, QuoteString), doc);
  }
  void Field(const char* key, std::vector<fs::path>& value, const char* doc) override {
    Line(key, Flow(value, [](const fs::path& p) { return QuoteString(p.string()); }), doc);
  }
  void Choice(const char* key, std::string& value, const std::vector<const char*>& allowed,
              const char* doc) override {
    std::string options;
    for (const char* a : allowed) options += std::string(options.empty() ? "" : "|") + a;
    Line(key, QuoteString(value), Str(doc, *doc ? " " : "", "[", options, "]").c_str());
  }

 protected:
  void BeginSection(const char* key, const char* doc) override {
    if (depth_ == 0 && out_.tellp() > 0) out_ << "\n";
    Comment(doc);
    out_ << Indent() << key << ":\n";
    ++depth_;
  }
  void EndSection() override { --depth_; }

 private:
  std::string Indent() const { return std::string(2 * depth_, ' '); }
  void Comment(const char* doc) {
    if (!with_docs_ || !doc || !*doc) return;
    std::istringstream lines(doc);
    std::string line;
    while (std::getline(lines, line)) out_ << Indent() << "# " << line << "\n";
  }
  void Line(const char* key, const std::string& value, const char* doc) {
    Comment(doc);
    out_ << Indent() << key << ": " << value << "\n";
  }
  template <typename T, typename F>
  static std::string Flow(const std::vector<T>& values, F format) {
    std::string s = "[";
    for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + format(values[i]);
    return s + "]";
  }

  bool with_docs_;
  int depth_ = 0;
  std::ostringstream out_;
};

}  // namespace

ConfigSource ConfigSource::FromFile(const fs::path& path) {
  if (!fs::exists(path)) throw UsageError(Str("config file '", path.string(), "' does not exist"));
  ConfigSource source;
  source.impl_->root = ParseYaml(ReadFileToString(path), path.string());
  source.impl_->file = fs::absolute(path).lexically_normal();
  return source;
}

ConfigSource ConfigSource::FromString(const std::string& yaml, const std::string& name) {
  ConfigSource source;
  source.impl_->root = ParseYaml(yaml, name);
  source.impl_->name = name;
  return source;
}

void ConfigSource::ApplyOverride(const std::string& assignment) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos)
    throw UsageError(Str("--set '", assignment, "': expected key.path=value"));
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  const std::vector<std::string> parts = SplitKey(key);
  if (parts.empty()) throw UsageError(Str("--set '", assignment, "': empty key"));
  for (const auto& part : parts)
    if (!ValidKeySegment(part))
      throw UsageError(Str("--set '", assignment, "': malformed key '", key,
                           "' (segments of letters, digits, '_' or '-', joined by '.')"));
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::ParserException& e) {
    throw UsageError(Str("--set '", assignment, "': cannot parse the value as YAML: ", e.msg));
  }
  if (value.empty() || parsed.IsNull())
    throw UsageError(Str("--set '", assignment, "': missing value"));

  YAML::Node current = impl_->root;
  std::string path;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    path = Join(path, parts[i]);
    YAML::Node child = current[parts[i]];
    if (!child.IsDefined() || child.IsNull()) {
      current[parts[i]] = YAML::Node(YAML::NodeType::Map);
      child = current[parts[i]];
    } else if (!child.IsMap()) {
      throw UsageError(Str("--set '", assignment, "': '", path, "' is a value, not a section"));
    }
    current.reset(child);
  }
  current[parts.back()] = parsed;
  // A later override replaces the origin of this key and of anything below it.
  for (auto it = impl_->overrides.begin(); it != impl_->overrides.end();) {
    if (it->first.rfind(key + ".", 0) == 0)
      it = impl_->overrides.erase(it);
    else
      ++it;
  }
  impl_->overrides[key] = assignment;
}

void ConfigSource::ApplyOverrides(const std::vector<std::string>& assignments) {
  for (const auto& a : assignments) ApplyOverride(a);
}

void ReadOptions(const ConfigSource& source, const std::function<void(OptionVisitor&)>& visit) {
  Reader reader(source.impl());
  visit(reader);
  reader.CheckUnknownKeys();
}

void CheckOptionsFrom(const ConfigSource& source, const std::function<void()>& check) {
  try {
    check();
  } catch (const ConfigError& e) {
    if (!e.where().empty()) throw;
    // Point at the value that failed, when the user set it.
    YAML::Node node = source.impl().root;
    bool found = true;
    for (const auto& part : SplitKey(e.key())) {
      if (!node.IsMap() || !node[part]) {
        found = false;
        break;
      }
      YAML::Node child = node[part];
      node.reset(child);
    }
    if (!found) throw e.WithWhere("default value");
    throw e.WithWhere(source.impl().Where(e.key(), &node));
  }
}

std::string OptionsToYaml(const std::function<void(OptionVisitor&)>& visit, bool with_docs) {
  Writer writer(with_docs);
  visit(writer);
  return writer.Text();
}

void WriteResolvedConfigText(const fs::path& dir, const std::string& yaml) {
  EnsureDirectory(dir);
  WriteFileAtomic(dir / "config.yaml",
                  "# Resolved configuration of this run (defaults + config file + overrides).\n"
                  "# Re-run with: --config " +
                      (dir / "config.yaml").string() + "\n" + yaml);
}

}  // namespace bodyslam
