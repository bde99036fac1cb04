#include "bodyslam/datasets/xlsx.h"

#include <tinyxml2.h>

#include <cctype>
#include <cstdlib>
#include <cstring>
#include <map>

#include "bodyslam/core/error.h"
#include "bodyslam/datasets/archive.h"

namespace bodyslam::datasets {

namespace fs = std::filesystem;
using tinyxml2::XMLDocument;
using tinyxml2::XMLElement;

namespace {

// Element and attribute names without a namespace prefix ("x:c" -> "c"): some writers prefix
// the SpreadsheetML namespace.
const char* LocalName(const char* name) {
  const char* colon = std::strrchr(name, ':');
  return colon ? colon + 1 : name;
}

bool Is(const XMLElement* e, const char* local) {
  return std::strcmp(LocalName(e->Name()), local) == 0;
}

const XMLElement* Child(const XMLElement* parent, const char* local) {
  for (const XMLElement* e = parent->FirstChildElement(); e; e = e->NextSiblingElement()) {
    if (Is(e, local)) return e;
  }
  return nullptr;
}

template <typename F>
void ForEachChild(const XMLElement* parent, const char* local, F f) {
  for (const XMLElement* e = parent->FirstChildElement(); e; e = e->NextSiblingElement()) {
    if (Is(e, local)) f(e);
  }
}

// The value of the attribute whose local name is `local` (e.g. `r:id`), or nullptr.
const char* Attribute(const XMLElement* e, const char* local) {
  for (const tinyxml2::XMLAttribute* a = e->FirstAttribute(); a; a = a->Next()) {
    if (std::strcmp(LocalName(a->Name()), local) == 0) return a->Value();
  }
  return nullptr;
}

void Parse(XMLDocument& doc, const std::string& xml, const fs::path& file,
           const std::string& part) {
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
    throw Error(Str(file.string(), ": ", part, " is not valid XML: ", doc.ErrorStr()));
  }
  if (!doc.RootElement()) throw Error(Str(file.string(), ": ", part, " has no root element"));
}

// Text of a string item (<si> or <is>): a plain <t>, or the concatenated <t> of its rich-text
// runs <r>; phonetic runs <rPh> are not part of the value.
std::string StringItemText(const XMLElement* si) {
  std::string text;
  for (const XMLElement* e = si->FirstChildElement(); e; e = e->NextSiblingElement()) {
    if (Is(e, "t")) {
      if (e->GetText()) text += e->GetText();
    } else if (Is(e, "r")) {
      if (const XMLElement* t = Child(e, "t"); t && t->GetText()) text += t->GetText();
    }
  }
  return text;
}

// Joins a relationship target to the folder of its source part ("xl/").
std::string ResolveTarget(const std::string& target) {
  if (!target.empty() && target[0] == '/') return target.substr(1);
  return "xl/" + target;
}

bool ParseDouble(const char* s, double* out) {
  if (!s || !*s) return false;
  char* end = nullptr;
  *out = std::strtod(s, &end);
  while (end && std::isspace(static_cast<unsigned char>(*end))) ++end;
  return end && *end == '\0';
}

}  // namespace

const XlsxCell& XlsxSheet::At(size_t row, size_t col) const {
  static const XlsxCell kEmpty;
  if (row >= rows.size() || col >= rows[row].size()) return kEmpty;
  return rows[row][col];
}

std::pair<size_t, size_t> ParseCellReference(const std::string& ref) {
  size_t i = 0, col = 0, row = 0;
  while (i < ref.size() && std::isalpha(static_cast<unsigned char>(ref[i]))) {
    col =
        col * 26 + static_cast<size_t>(std::toupper(static_cast<unsigned char>(ref[i])) - 'A' + 1);
    ++i;
  }
  const size_t letters = i;
  while (i < ref.size() && std::isdigit(static_cast<unsigned char>(ref[i]))) {
    row = row * 10 + static_cast<size_t>(ref[i] - '0');
    ++i;
  }
  if (letters == 0 || letters > 3 || i == letters || i != ref.size() || row == 0) {
    throw Error(Str("malformed cell reference '", ref, "'"));
  }
  return {row - 1, col - 1};
}

XlsxSheet ReadXlsxFirstSheet(const fs::path& path) {
  const auto parts = ReadArchiveEntries(path, [](const std::string& name) {
    return name.rfind("xl/", 0) == 0 &&
           (name.size() > 4 && (name.compare(name.size() - 4, 4, ".xml") == 0 ||
                                name.compare(name.size() - 5, 5, ".rels") == 0));
  });
  auto part = [&](const std::string& name) -> const std::string* {
    const auto it = parts.find(name);
    return it == parts.end() ? nullptr : &it->second;
  };
  if (!part("xl/workbook.xml")) {
    throw Error(Str(path.string(), ": not an .xlsx workbook (no xl/workbook.xml in the zip)"));
  }

  // First sheet: its name and relationship id (workbook.xml), then its part (workbook.xml.rels).
  XlsxSheet sheet;
  std::string sheet_part = "xl/worksheets/sheet1.xml";
  {
    XMLDocument wb;
    Parse(wb, *part("xl/workbook.xml"), path, "xl/workbook.xml");
    const XMLElement* sheets = Child(wb.RootElement(), "sheets");
    const XMLElement* first = sheets ? Child(sheets, "sheet") : nullptr;
    if (!first) throw Error(Str(path.string(), ": xl/workbook.xml lists no sheet"));
    if (const char* n = Attribute(first, "name")) sheet.name = n;
    const char* rid = Attribute(first, "id");
    if (rid && part("xl/_rels/workbook.xml.rels")) {
      XMLDocument rels;
      Parse(rels, *part("xl/_rels/workbook.xml.rels"), path, "xl/_rels/workbook.xml.rels");
      ForEachChild(rels.RootElement(), "Relationship", [&](const XMLElement* r) {
        const char* id = r->Attribute("Id");
        const char* target = r->Attribute("Target");
        if (id && target && std::strcmp(id, rid) == 0) sheet_part = ResolveTarget(target);
      });
    }
  }
  const std::string* sheet_xml = part(sheet_part);
  if (!sheet_xml)
    throw Error(Str(path.string(), ": the first sheet's part ", sheet_part, " is missing"));

  std::vector<std::string> shared;
  if (const std::string* sst_xml = part("xl/sharedStrings.xml")) {
    XMLDocument sst;
    Parse(sst, *sst_xml, path, "xl/sharedStrings.xml");
    ForEachChild(sst.RootElement(), "si",
                 [&](const XMLElement* si) { shared.push_back(StringItemText(si)); });
  }

  XMLDocument ws;
  Parse(ws, *sheet_xml, path, sheet_part);
  const XMLElement* data = Child(ws.RootElement(), "sheetData");
  if (!data) throw Error(Str(path.string(), ": ", sheet_part, " has no <sheetData>"));
  size_t next_row = 0;
  ForEachChild(data, "row", [&](const XMLElement* row_el) {
    size_t row = next_row;
    if (const char* r = row_el->Attribute("r")) {
      double v = 0;
      if (!ParseDouble(r, &v) || v < 1) {
        throw Error(Str(path.string(), ": ", sheet_part, ": malformed row number '", r, "'"));
      }
      row = static_cast<size_t>(v) - 1;
    }
    next_row = row + 1;
    size_t next_col = 0;
    ForEachChild(row_el, "c", [&](const XMLElement* c) {
      size_t col = next_col;
      std::string ref = Str("row ", row + 1, " column ", col + 1);
      if (const char* r = c->Attribute("r")) {
        try {
          const auto rc = ParseCellReference(r);
          if (rc.first != row) {
            throw Error(Str("cell ", r, " is inside row ", row + 1));
          }
          col = rc.second;
        } catch (const Error& e) {
          throw Error(Str(path.string(), ": ", sheet_part, ": ", e.what()));
        }
        ref = r;
      }
      next_col = col + 1;
      XlsxCell cell;
      const char* type = c->Attribute("t");
      const std::string t = type ? type : "n";
      const XMLElement* v = Child(c, "v");
      const char* vtext = v ? v->GetText() : nullptr;
      if (t == "inlineStr") {
        if (const XMLElement* is = Child(c, "is")) {
          cell.type = XlsxCell::Type::kString;
          cell.text = StringItemText(is);
        }
      } else if (!vtext) {
        // No value: an empty (styled) cell.
      } else if (t == "s") {
        double index = -1;
        if (!ParseDouble(vtext, &index) || index < 0 ||
            index >= static_cast<double>(shared.size())) {
          throw Error(Str(path.string(), ": ", sheet_part, " cell ", ref, ": shared string index '",
                          vtext, "' out of range (", shared.size(), " strings)"));
        }
        cell.type = XlsxCell::Type::kString;
        cell.text = shared[static_cast<size_t>(index)];
      } else if (t == "str" || t == "d") {
        cell.type = XlsxCell::Type::kString;
        cell.text = vtext;
      } else if (t == "b") {
        cell.type = XlsxCell::Type::kBool;
        cell.number = std::strcmp(vtext, "0") == 0 ? 0.0 : 1.0;
      } else if (t == "e") {
        cell.type = XlsxCell::Type::kError;
        cell.text = vtext;
      } else if (t == "n") {
        if (!ParseDouble(vtext, &cell.number)) {
          throw Error(Str(path.string(), ": ", sheet_part, " cell ", ref, ": '", vtext,
                          "' is not a number"));
        }
        cell.type = XlsxCell::Type::kNumber;
        cell.text = vtext;
      } else {
        throw Error(
            Str(path.string(), ": ", sheet_part, " cell ", ref, ": unknown cell type '", t, "'"));
      }
      if (sheet.rows.size() <= row) sheet.rows.resize(row + 1);
      auto& cells = sheet.rows[row];
      if (cells.size() <= col) cells.resize(col + 1);
      cells[col] = cell;
    });
  });
  return sheet;
}

}  // namespace bodyslam::datasets
