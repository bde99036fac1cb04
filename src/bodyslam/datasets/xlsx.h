// A small reader of Office Open XML workbooks (.xlsx; ECMA-376 Part 1, SpreadsheetML): the zip
// container through libarchive, the XML through tinyxml2. It reads the cell values of one
// worksheet: numbers, shared strings (xl/sharedStrings.xml, including rich-text runs), inline
// strings, formula string results and booleans, each cell placed by its reference (`C7`), so
// sparse rows and omitted empty cells land in the right column. Styles and formulas are ignored
// (a formula cell yields its cached value). Used for EndoSLAM's pose workbooks.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace bodyslam::datasets {

struct XlsxCell {
  enum class Type { kEmpty, kNumber, kString, kBool, kError };
  Type type = Type::kEmpty;
  double number = 0;  // kNumber, kBool (0/1)
  std::string text;   // kString, kError; for kNumber the literal as stored
  bool empty() const { return type == Type::kEmpty; }
};

struct XlsxSheet {
  std::string name;                         // the sheet's name in the workbook
  std::vector<std::vector<XlsxCell>> rows;  // rows[r][c], 0-based (A1 = rows[0][0]); ragged
  // The cell at 0-based (row, col), or an empty cell when outside the stored area.
  const XlsxCell& At(size_t row, size_t col) const;
};

// The first worksheet of the workbook (the first <sheet> of xl/workbook.xml, resolved through
// xl/_rels/workbook.xml.rels; xl/worksheets/sheet1.xml when the workbook has no relationships).
// Throws Error naming the file (and the part and cell) when it is not a readable workbook.
XlsxSheet ReadXlsxFirstSheet(const std::filesystem::path& path);

// "C7" -> {6, 2} (0-based row, col); "AB12" -> {11, 27}. Throws Error on a malformed reference.
std::pair<size_t, size_t> ParseCellReference(const std::string& ref);

}  // namespace bodyslam::datasets
