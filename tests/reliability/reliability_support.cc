#include "reliability_support.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "bodyslam/core/file_util.h"
#include "subprocess.h"

namespace bodyslam::reliability {
namespace fs = std::filesystem;

fs::path TinySequence(const fs::path& dir) {
  // Rendered once per build tree and shared (read-only) by every test process: rendered into a
  // private folder, then renamed into place (a concurrent test that lost the race uses the
  // winner's). Tests that damage a sequence work on a CopySequence().
  const fs::path seq =
      fs::path(BODYSLAM_BINARY_DIR) / "tests" / "reliability" / "tiny_seq_64x48_14";
  if (fs::exists(seq / "intrinsics.yaml")) return seq;
  // Not dir / "seq": callers copy the shared sequence there (CopySequence), and a render that
  // lost the race below would still be in the way.
  const fs::path mine = dir / "tiny_seq_render";
  const auto r = testing::RunBodyslam({"synth", "--out", mine.string(), "--frames", "14", "--width",
                                       "64", "--height", "48", "--seed", "3"},
                                      dir / "synth.log");
  if (r.exit_code != 0) {
    ADD_FAILURE() << "bodyslam synth failed:\n" << r.output;
    return mine;
  }
  std::error_code ec;
  fs::create_directories(seq.parent_path(), ec);
  fs::rename(mine, seq, ec);
  if (!fs::exists(seq / "intrinsics.yaml")) return mine;
  fs::remove_all(mine, ec);  // lost the race: the winner's copy is used, ours is left over
  return seq;
}

fs::path WriteTinyTrainConfig(const fs::path& dir, const fs::path& sequence, int64_t steps,
                              int checkpoint_every) {
  fs::create_directories(dir);
  const fs::path file = dir / "train.yaml";
  std::ofstream out(file);
  out << "data:\n"
      << "  train: [" << sequence.string() << "]\n"
      << "  crop: 32\n"
      << "  workers: 1\n"
      << "model:\n"
      << "  encoder_widths: [4, 8, 16]\n"
      << "  residual_blocks: 1\n"
      << "  pose_conv_width: 16\n"
      << "  pose_hidden: 8\n"
      << "  discriminator: {base_width: 4, n_layers: 2}\n"
      << "train:\n"
      << "  batch_size: 2\n"
      << "  steps: " << steps << "\n"
      << "  pool_size: 4\n"
      << "  log_every: 1\n"
      << "  sample_every: 0\n"
      << "  checkpoint_every: " << checkpoint_every << "\n"
      << "  keep_checkpoints: 2\n"
      << "  val_every: 0\n"
      << "  best_metric: loss\n"
      << "runtime:\n"
      << "  threads: 1\n";
  return file;
}

int CsvRows(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return 0;
  int rows = -1;  // the header
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) ++rows;
  return std::max(rows, 0);
}

std::vector<std::string> LossColumns(const fs::path& metrics_csv) {
  std::istringstream in(ReadFileToString(metrics_csv));
  std::vector<std::string> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    for (int k = 0; k < 2; ++k) line = line.substr(0, line.rfind(','));
    rows.push_back(line);
  }
  return rows;
}

fs::path CopySequence(const fs::path& from, const fs::path& to) {
  fs::create_directories(to.parent_path());
  fs::copy(from, to, fs::copy_options::recursive);
  return to;
}

}  // namespace bodyslam::reliability
