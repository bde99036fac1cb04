// The .xlsx reader: cell references, shared and inline strings, rich text, numbers, booleans,
// sparse cells placed by reference, the sheet found through the workbook relationships.
#include "bodyslam/datasets/xlsx.h"

#include <gtest/gtest.h>

#include "bodyslam/core/error.h"
#include "support/test_support.h"
#include "test_data.h"

namespace bodyslam {
namespace {

namespace fs = std::filesystem;
using datasets::XlsxCell;

TEST(Xlsx, ParsesCellReferences) {
  EXPECT_EQ(datasets::ParseCellReference("A1"), (std::pair<size_t, size_t>{0, 0}));
  EXPECT_EQ(datasets::ParseCellReference("C7"), (std::pair<size_t, size_t>{6, 2}));
  EXPECT_EQ(datasets::ParseCellReference("Z3"), (std::pair<size_t, size_t>{2, 25}));
  EXPECT_EQ(datasets::ParseCellReference("AB12"), (std::pair<size_t, size_t>{11, 27}));
  EXPECT_EQ(datasets::ParseCellReference("XFD1048576"),
            (std::pair<size_t, size_t>{1048575, 16383}));
  for (const char* bad : {"", "12", "A", "A0", "1A", "A1B"}) {
    EXPECT_THROW(datasets::ParseCellReference(bad), Error) << bad;
  }
}

TEST(Xlsx, ReadsCellsByReferenceWithEveryValueKind) {
  const fs::path dir = testing::TempDir("xlsx");
  // Row 1: a shared string, an inline string, a gap (C1 omitted), a boolean. Row 3 (row 2
  // omitted): numbers incl. an exponent, a formula with a cached string, an empty styled cell,
  // a far column (AB) holding an escaped shared string.
  const std::string rows =
      "<row r=\"1\"><c r=\"A1\" t=\"s\"><v>1</v></c><c r=\"B1\" t=\"inlineStr\"><is><t>inline "
      "text</t></is></c><c r=\"D1\" t=\"b\"><v>1</v></c></row>"
      "<row r=\"3\"><c r=\"A3\"><v>-1.25e-3</v></c><c r=\"B3\" t=\"n\"><v>42</v></c>"
      "<c r=\"C3\" t=\"str\"><f>A3&amp;\"x\"</f><v>cached</v></c><c r=\"E3\" s=\"2\"/>"
      "<c r=\"AB3\" t=\"s\"><v>0</v></c></row>";
  testing::WriteXlsx(dir / "book.xlsx", rows, {"zero &amp; co", "trans_x"});
  const datasets::XlsxSheet sheet = datasets::ReadXlsxFirstSheet(dir / "book.xlsx");
  EXPECT_EQ(sheet.name, "Poses");
  ASSERT_EQ(sheet.rows.size(), 3u);
  EXPECT_EQ(sheet.At(0, 0).type, XlsxCell::Type::kString);
  EXPECT_EQ(sheet.At(0, 0).text, "trans_x");
  EXPECT_EQ(sheet.At(0, 1).text, "inline text");
  EXPECT_TRUE(sheet.At(0, 2).empty());
  EXPECT_EQ(sheet.At(0, 3).type, XlsxCell::Type::kBool);
  EXPECT_EQ(sheet.At(0, 3).number, 1.0);
  EXPECT_TRUE(sheet.rows[1].empty());
  EXPECT_EQ(sheet.At(2, 0).type, XlsxCell::Type::kNumber);
  EXPECT_DOUBLE_EQ(sheet.At(2, 0).number, -1.25e-3);
  EXPECT_DOUBLE_EQ(sheet.At(2, 1).number, 42.0);
  EXPECT_EQ(sheet.At(2, 2).text, "cached");
  EXPECT_TRUE(sheet.At(2, 4).empty());
  EXPECT_EQ(sheet.At(2, 27).text, "zero & co");
  EXPECT_TRUE(sheet.At(9, 9).empty());
}

TEST(Xlsx, RichTextSharedStringsAreConcatenated) {
  const fs::path dir = testing::TempDir("xlsx_rich");
  // WriteXlsx wraps each item in <si><t>..</t></si>; the first item closes that early to add a
  // rich-text item (runs <r><t>..</t></r> and a phonetic run <rPh>, which is not part of the
  // value). Items: 0 = "", 1 = "quot_w", 2 = "last".
  testing::WriteXlsx(dir / "rich.xlsx",
                     "<row r=\"1\"><c r=\"A1\" t=\"s\"><v>0</v></c><c r=\"B1\" t=\"s\"><v>1</v>"
                     "</c><c r=\"C1\" t=\"s\"><v>2</v></c></row>",
                     {"</t></si><si><r><t>quot</t></r><r><rPr><b/></rPr><t>_w</t></r>"
                      "<rPh><t>ignored</t></rPh></si><si><t>last"});
  const auto sheet = datasets::ReadXlsxFirstSheet(dir / "rich.xlsx");
  EXPECT_EQ(sheet.At(0, 0).text, "");
  EXPECT_EQ(sheet.At(0, 1).text, "quot_w");
  EXPECT_EQ(sheet.At(0, 2).text, "last");
}

TEST(Xlsx, ErrorsNameTheFileAndCell) {
  const fs::path dir = testing::TempDir("xlsx_bad");
  testing::WriteXlsx(dir / "bad.xlsx", "<row r=\"2\"><c r=\"B2\" t=\"s\"><v>5</v></c></row>",
                     {"a"});
  try {
    datasets::ReadXlsxFirstSheet(dir / "bad.xlsx");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.xlsx"), std::string::npos) << m;
    EXPECT_NE(m.find("B2"), std::string::npos) << m;
  }
  testing::WriteArchive(dir / "notabook.xlsx", {{"hello.txt", "hi"}}, /*zip=*/true);
  EXPECT_THROW(datasets::ReadXlsxFirstSheet(dir / "notabook.xlsx"), Error);
  testing::WriteText(dir / "plain.xlsx", "not a zip");
  EXPECT_THROW(datasets::ReadXlsxFirstSheet(dir / "plain.xlsx"), Error);
}

}  // namespace
}  // namespace bodyslam
