#include "bodyslam/core/file_util.h"

#include <sys/stat.h>

#include "bodyslam/core/error.h"
#include "support/test_support.h"

namespace bodyslam {
namespace {
namespace fs = std::filesystem;

TEST(FileUtil, AtomicWriteReplacesWholeFile) {
  const fs::path dir = testing::TempDir();
  WriteFileAtomic(dir / "a.txt", "first");
  WriteFileAtomic(dir / "a.txt", "second");
  EXPECT_EQ(ReadFileToString(dir / "a.txt"), "second");
  // No temporaries left behind.
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  EXPECT_EQ(n, 1);
}

TEST(FileUtil, FailedWriteKeepsPreviousFile) {
  const fs::path dir = testing::TempDir();
  WriteFileAtomic(dir / "a.txt", "good");
  EXPECT_THROW(WriteFileAtomic(dir / "a.txt",
                               [](std::ostream& out) {
                                 out << "partial";
                                 throw Error("interrupted");
                               }),
               Error);
  EXPECT_EQ(ReadFileToString(dir / "a.txt"), "good");
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  EXPECT_EQ(n, 1);
}

TEST(FileUtil, UnwritableFolderNamesPath) {
  try {
    WriteFileAtomic("/proc/definitely/not/here.txt", "x");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/definitely/not/here.txt"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ReadFileToString("/nonexistent/file"), Error);
}

}  // namespace
}  // namespace bodyslam
