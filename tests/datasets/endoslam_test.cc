// EndoSLAM: a real-camera trajectory (Frames/frame_NNNNNN.jpg, Poses/*.xlsx with a leading
// index column, ImageFrame, Pose_Index, trans_*, quot_* x y z w) with Calibration/cam.txt two
// levels up, and a UnityCam trajectory (Poses/*.csv in Unity's left-handed frame, relative
// depth PNGs), converted and checked in the project's conventions.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/datasets/datasets.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/sequence.h"
#include "support/test_support.h"
#include "test_data.h"

namespace bodyslam {
namespace {

namespace fs = std::filesystem;

constexpr int kW = 32, kH = 24;
constexpr double kUnityDt = 0.0333334;  // the released CSVs' time(s) step (~30 fps)

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::string NumberCell(const std::string& ref, double v) {
  return "<c r=\"" + ref + "\"><v>" + Num(v) + "</v></c>";
}

// Writes the trajectory; poses[k] is written for frame `frames_with_pose[k]`, in units of
// `unit_m` metres, as camera-to-world.
fs::path MakeRealTrajectory(const fs::path& root, const std::vector<int>& frames_with_pose,
                            double unit_m) {
  const fs::path cam = root / "Cameras/HighCam";
  const fs::path traj = cam / "Colon-IV/TumorfreeTrajectory_1";
  fs::create_directories(traj / "Frames");
  testing::WriteText(cam / "Calibration/cam.txt", "fx: 27.5\nfy: 28.25\ncx: 15.25\ncy: 11.75\n");
  for (int f = 10; f <= 13; ++f) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%06d.jpg", f);
    cv::imwrite((traj / "Frames" / name).string(), testing::Pattern(kW, kH, f - 10));
  }
  // Header row as pandas.to_excel writes it: an unnamed index column A, then the named columns;
  // header strings shared, one inline. The sheet's rows reference cells explicitly.
  const std::vector<std::string> shared = {"ImageFrame", "Pose_Index", "trans_x", "trans_y",
                                           "trans_z",    "quot_x",     "quot_y",  "quot_z"};
  std::string rows = "<row r=\"1\">";
  const char* cols = "BCDEFGHI";
  for (int c = 0; c < 8; ++c) {
    rows += Str("<c r=\"", cols[c], "1\" t=\"s\"><v>", c, "</v></c>");
  }
  rows += "<c r=\"J1\" t=\"inlineStr\"><is><t>quot_w</t></is></c></row>";
  const auto poses = testing::Motion(static_cast<int>(frames_with_pose.size()));
  for (size_t k = 0; k < poses.size(); ++k) {
    const int r = static_cast<int>(k) + 2;
    const Eigen::Vector3d t = poses[k].translation() / unit_m;
    const Eigen::Vector4d q = geometry::QuaternionToXyzw(Eigen::Quaterniond(poses[k].rotation()));
    rows += Str("<row r=\"", r, "\">") + NumberCell(Str("A", r), static_cast<double>(k)) +
            NumberCell(Str("B", r), frames_with_pose[k]) + NumberCell(Str("C", r), k) +
            NumberCell(Str("D", r), t.x()) + NumberCell(Str("E", r), t.y()) +
            NumberCell(Str("F", r), t.z()) + NumberCell(Str("G", r), q[0]) +
            NumberCell(Str("H", r), q[1]) + NumberCell(Str("I", r), q[2]) +
            NumberCell(Str("J", r), q[3]) + Str("<c r=\"K", r, "\" s=\"3\"/>") + "</row>";
  }
  testing::WriteXlsx(traj / "Poses/low_high_pose_colon_test_1_high_images.xlsx", rows, shared);
  return traj;
}

void ExpectPose(const geometry::Pose3& got, const geometry::Pose3& want, const std::string& what) {
  EXPECT_LT((got.translation() - want.translation()).norm(), 1e-9) << what;
  EXPECT_LT(geometry::RotationAngleBetween(got.rotation(), want.rotation()), 1e-9) << what;
}

TEST(Endoslam, XlsxPosesPairByImageFrame) {
  const fs::path root = testing::TempDir("endoslam");
  const fs::path traj = MakeRealTrajectory(root, {10, 11, 13}, 1.0);  // frame 12 has no pose
  ASSERT_EQ(datasets::DetectDatasetKind(traj), datasets::DatasetKind::kEndoslam);
  const fs::path out = testing::TempDir("endoslam_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, {});
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), 3u);
  EXPECT_DOUBLE_EQ(seq.intrinsics().fx, 27.5);
  EXPECT_DOUBLE_EQ(seq.intrinsics().fy, 28.25);
  EXPECT_DOUBLE_EQ(seq.intrinsics().cx, 15.25);
  EXPECT_DOUBLE_EQ(seq.intrinsics().cy, 11.75);
  EXPECT_FALSE(seq.has_depth());
  const auto poses = testing::Motion(3);
  const int frames[] = {10, 11, 13};
  for (int k = 0; k < 3; ++k) {
    ExpectPose(seq.groundtruth()[k].world_from_cam, poses[k], Str("row ", k));
    EXPECT_NEAR(seq.Timestamp(k), frames[k] / 20.0, 1e-12);  // ImageFrame / 20 fps
    cv::Mat diff;
    cv::absdiff(seq.Rgb(k), testing::Pattern(kW, kH, frames[k] - 10), diff);
    EXPECT_LT(cv::mean(diff)[0], 3.0) << "row " << k;
  }
}

// Rows whose ImageFrame has no image (more rows than frames) are skipped with a warning.
TEST(Endoslam, RowsWithoutAnImageAreSkippedWithAWarning) {
  const fs::path root = testing::TempDir("endoslam_extra");
  const fs::path traj = MakeRealTrajectory(root, {10, 11, 14, 13}, 1.0);  // no frame_000014.jpg
  const fs::path out = testing::TempDir("endoslam_extra_out") / "seq";
  const auto s = datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, {});
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), 3u);
  const auto poses = testing::Motion(4);
  ExpectPose(seq.groundtruth()[2].world_from_cam, poses[3], "ImageFrame 13");
  bool warned = false;
  for (const auto& w : s.warnings)
    warned |= w.find("1 row(s) name a frame with no image") != std::string::npos &&
              w.find("ImageFrame 14") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(Endoslam, UnitAndDirectionOptions) {
  const fs::path root = testing::TempDir("endoslam_mm");
  const fs::path traj = MakeRealTrajectory(root, {10, 11}, 1e-3);  // written in millimetres
  datasets::ConvertOptions options;
  options.endoslam.position_unit_m = 1e-3;
  const fs::path out = testing::TempDir("endoslam_mm_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, options);
  const auto poses = testing::Motion(2);
  ExpectPose(io::Sequence::Open(out).groundtruth()[1].world_from_cam, poses[1], "mm");

  options.endoslam.pose_direction = datasets::PoseDirection::kWorldToCam;
  const fs::path out2 = testing::TempDir("endoslam_w2c_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out2, options);
  ExpectPose(io::Sequence::Open(out2).groundtruth()[1].world_from_cam,
             geometry::InversePose(poses[1]), "world_to_cam");
}

TEST(Endoslam, BadCellIsNamed) {
  const fs::path root = testing::TempDir("endoslam_bad");
  const fs::path traj = root / "Traj";
  fs::create_directories(traj / "Frames");
  cv::imwrite((traj / "Frames/frame_000000.jpg").string(), testing::Pattern(kW, kH, 0));
  testing::WriteXlsx(
      traj / "Poses/p.xlsx",
      "<row r=\"1\"><c r=\"A1\" t=\"s\"><v>0</v></c><c r=\"B1\" t=\"s\"><v>1</v></c>"
      "<c r=\"C1\" t=\"s\"><v>2</v></c><c r=\"D1\" t=\"s\"><v>3</v></c><c r=\"E1\" "
      "t=\"s\"><v>4</v></c><c r=\"F1\" t=\"s\"><v>5</v></c><c r=\"G1\" t=\"s\"><v>6</v>"
      "</c></row><row r=\"2\"><c r=\"A2\"><v>0</v></c><c r=\"B2\" t=\"inlineStr\"><is>"
      "<t>oops</t></is></c></row>",
      {"trans_x", "trans_y", "trans_z", "quat_x", "quat_y", "quat_z", "quat_w"});
  datasets::ConvertOptions options;
  options.endoslam.pinhole = {20, 20, 16, 12};
  try {
    datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, testing::TempDir("x") / "s",
                             options);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("p.xlsx"), std::string::npos) << m;
    EXPECT_NE(m.find("B2"), std::string::npos) << m;
  }
}

// Unity: left-handed, y up, z forward; the camera looks along its +z.
TEST(Endoslam, UnityPoseTransformIsAProperRotationWithTheRightAxes) {
  const double yaw = 0.7;  // about Unity's +y: forward (0, 0, 1) turns towards +x
  const Eigen::Quaterniond q =
      geometry::QuaternionFromXyzw(0, std::sin(yaw / 2), 0, std::cos(yaw / 2));
  const geometry::Pose3 T = datasets::UnityToOpenCv(Eigen::Vector3d(1, 2, 3), q);
  const Eigen::Matrix3d R = T.rotation();
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  // Unity forward after the yaw is (sin, 0, cos); with z flipped: (sin, 0, -cos) = camera +z.
  EXPECT_LT((R.col(2) - Eigen::Vector3d(std::sin(yaw), 0, -std::cos(yaw))).norm(), 1e-12);
  // OpenCV's y points down: Unity's -y, unchanged by the yaw and by the z flip.
  EXPECT_LT((R.col(1) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  // Right (Unity (cos, 0, -sin) after the yaw) with z flipped.
  EXPECT_LT((R.col(0) - Eigen::Vector3d(std::cos(yaw), 0, std::sin(yaw))).norm(), 1e-12);
  EXPECT_LT((T.translation() - Eigen::Vector3d(1, 2, -3)).norm(), 1e-12);
}

TEST(Endoslam, UnityCamCsvPosesAndRelativeDepth) {
  const fs::path traj = testing::TempDir("unity") / "UnityCam/Colon";
  fs::create_directories(traj / "Frames");
  fs::create_directories(traj / "Pixelwise Depths");
  std::string csv = "tX,tY,tZ,rX,rY,rZ,rW,time\n";
  const int n = 3;
  for (int i = 0; i < n; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "image_%04d.png", i);
    cv::imwrite((traj / "Frames" / name).string(), testing::Pattern(kW, kH, i));
    cv::Mat grey(kH, kW, CV_8UC1);
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) grey.at<uint8_t>(v, u) = static_cast<uint8_t>((u + v + i) % 200);
    cv::Mat rgb;
    cv::cvtColor(grey, rgb, cv::COLOR_GRAY2BGR);  // grey stored as colour
    cv::imwrite((traj / "Pixelwise Depths" / ("aov_" + std::string(name))).string(), rgb);
    const double yaw = 0.1 * i;
    csv += Str(Num(0.5 * i), ",", Num(0.25), ",", Num(1.0 + i), ",0,", Num(std::sin(yaw / 2)),
               ",0,", Num(std::cos(yaw / 2)), ",", Num(kUnityDt * i), "\n");
  }
  testing::WriteText(traj / "Poses/poses.csv", csv);
  datasets::ConvertOptions options;
  options.endoslam.pinhole = {156.0, 156.0, 159.5, 159.5};
  options.endoslam.unity_depth_scale = 2.0;
  const fs::path out = testing::TempDir("unity_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, options);
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), 3u);
  for (int i = 0; i < n; ++i) {
    const double yaw = 0.1 * i;
    const geometry::Pose3& T = seq.groundtruth()[i].world_from_cam;
    EXPECT_LT((T.translation() - Eigen::Vector3d(0.5 * i, 0.25, -(1.0 + i))).norm(), 1e-9);
    EXPECT_LT((T.rotation().col(2) - Eigen::Vector3d(std::sin(yaw), 0, -std::cos(yaw))).norm(),
              1e-9);
    EXPECT_NEAR(seq.Timestamp(i), kUnityDt * i, 1e-12);
    const cv::Mat d = seq.Depth(i);
    for (int v = 0; v < kH; ++v) {
      for (int u = 0; u < kW; ++u) {
        const int g = (u + v + i) % 200;
        ASSERT_NEAR(d.at<float>(v, u), g / 255.0 * 2.0, 0.5e-4 + 1e-7) << u << "," << v;
      }
    }
  }
}

TEST(Endoslam, NoCalibrationIsAClearError) {
  const fs::path traj = testing::TempDir("unity_nocal") / "Colon";
  fs::create_directories(traj / "Frames");
  cv::imwrite((traj / "Frames/image_0000.png").string(), testing::Pattern(kW, kH, 0));
  testing::WriteText(traj / "Poses/p.csv", "tX,tY,tZ,rX,rY,rZ,rW,time\n0,0,0,0,0,0,1,0\n");
  try {
    datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, testing::TempDir("x") / "s",
                             {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("endoslam.pinhole"), std::string::npos) << e.what();
  }
}

// A UnityCam folder with frames image_NNNN.png for `numbers` and the given poses CSV text.
fs::path MakeUnity(const std::string& name, const std::vector<int>& numbers,
                   const std::string& csv) {
  const fs::path traj = testing::TempDir(name) / "UnityCam/Stomach";
  fs::create_directories(traj / "Frames");
  for (int n : numbers) {
    char file[32];
    std::snprintf(file, sizeof(file), "image_%04d.png", n);
    cv::imwrite((traj / "Frames" / file).string(), testing::Pattern(kW, kH, n % 50));
  }
  testing::WriteText(traj / "Poses/stomach_position_rotation.csv", csv);
  return traj;
}

// Row k of a released-style CSV: position (k, 2k, 0.5), a rotation that turns with k, time(s)
// = t0 + k * dt.
std::string UnityRow(int k, double t0, double dt) {
  const double yaw = 0.01 * k;
  return Str(Num(k), ",", Num(2.0 * k), ",0.5,0,", Num(std::sin(yaw / 2)), ",0,",
             Num(std::cos(yaw / 2)), ",", Num(t0 + dt * k), "\n");
}

datasets::ConvertOptions UnityOptions() {
  datasets::ConvertOptions options;
  options.endoslam.pinhole = {156.0, 156.0, 159.5, 159.5};
  return options;
}

std::string SourceYaml(const fs::path& out) { return ReadFileToString(out / "source.yaml"); }

// Issue #20: image_0000..0004 and then every 100th frame; each must get the row of its own number
// (not of its rank), and the time(s) column its timestamp.
TEST(Endoslam, SparseUnityFramesGetTheRowOfTheirOwnNumber) {
  std::string csv = "tX,tY,tZ,rX,rY,rZ,rW,time(s)\n";
  for (int k = 0; k < 320; ++k) csv += UnityRow(k, 0.5, kUnityDt);
  const std::vector<int> numbers = {0, 1, 2, 3, 4, 100, 200, 300};
  const fs::path traj = MakeUnity("unity_sparse", numbers, csv);
  const fs::path out = testing::TempDir("unity_sparse_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, UnityOptions());
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), numbers.size());
  for (size_t i = 0; i < numbers.size(); ++i) {
    const int k = numbers[i];
    const double yaw = 0.01 * k;
    const geometry::Pose3 want = datasets::UnityToOpenCv(
        Eigen::Vector3d(k, 2.0 * k, 0.5),
        geometry::QuaternionFromXyzw(0, std::sin(yaw / 2), 0, std::cos(yaw / 2)));
    ExpectPose(seq.groundtruth()[i].world_from_cam, want, Str("image_", k));
    EXPECT_NEAR(seq.Timestamp(i), 0.5 + kUnityDt * k, 1e-9) << "image_" << k;
  }
  const std::string source = SourceYaml(out);
  EXPECT_NE(source.find("data row NNNN"), std::string::npos) << source;
  EXPECT_NE(source.find("`time(s)` column"), std::string::npos) << source;
}

// The released CSVs end in a line cut off by the recorder: warn, name the line, keep the rest.
TEST(Endoslam, TruncatedLastCsvRowWarnsAndTheCompleteRowsAreRead) {
  std::string csv = "tX,tY,tZ,rX,rY,rZ,rW,time(s)\n";
  for (int k = 0; k < 5; ++k) csv += UnityRow(k, 0, kUnityDt);
  csv += "5,10,0.5,0";  // line 7: 4 of 8 fields
  const fs::path traj = MakeUnity("unity_cut", {0, 1, 2, 3, 4, 5}, csv);
  const fs::path out = testing::TempDir("unity_cut_out") / "seq";
  const auto s =
      datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, UnityOptions());
  EXPECT_EQ(s.frames, 5u);  // image_0005 has no complete row
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), 5u);
  EXPECT_NEAR(seq.groundtruth()[4].world_from_cam.translation().x(), 4.0, 1e-12);
  const std::string source = SourceYaml(out);
  EXPECT_NE(source.find("stomach_position_rotation.csv:7: incomplete last row (4 of 8 fields"),
            std::string::npos)
      << source;
  EXPECT_NE(source.find("image_0005.png on have no row"), std::string::npos) << source;
}

TEST(Endoslam, IncompleteCsvRowBeforeTheLastIsAnErrorNamingTheLine) {
  std::string csv = "tX,tY,tZ,rX,rY,rZ,rW,time(s)\n" + UnityRow(0, 0, kUnityDt) + "1,2,0.5,0\n" +
                    UnityRow(2, 0, kUnityDt);
  const fs::path traj = MakeUnity("unity_mid", {0, 1, 2}, csv);
  try {
    datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, testing::TempDir("x") / "s",
                             UnityOptions());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stomach_position_rotation.csv:3: no value for ry"),
              std::string::npos)
        << e.what();
  }
}

TEST(Endoslam, TimeSecondsColumnGivesTheTimestamps) {
  std::string csv = "tX,tY,tZ,rX,rY,rZ,rW,time(s)\n";
  for (int k = 0; k < 3; ++k) csv += UnityRow(k, 12.25, kUnityDt);
  const fs::path traj = MakeUnity("unity_time", {0, 1, 2}, csv);
  const fs::path out = testing::TempDir("unity_time_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, UnityOptions());
  const io::Sequence seq = io::Sequence::Open(out);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(seq.Timestamp(k), 12.25 + kUnityDt * k, 1e-9);
  EXPECT_NE(SourceYaml(out).find("timestamps: the CSV's `time(s)` column"), std::string::npos);

  // Without a time column the timestamps are frame number / 30 fps, and source.yaml says so.
  std::string no_time = "tX,tY,tZ,rX,rY,rZ,rW\n0,0,0,0,0,0,1\n1,0,0,0,0,0,1\n";
  const fs::path traj2 = MakeUnity("unity_notime", {0, 1}, no_time);
  const fs::path out2 = testing::TempDir("unity_notime_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj2, out2, UnityOptions());
  EXPECT_NEAR(io::Sequence::Open(out2).Timestamp(1), 1.0 / 30, 1e-12);
  EXPECT_NE(SourceYaml(out2).find("frame number / 30 fps (the CSV has no time column)"),
            std::string::npos);
}

// Rows at twice the frame rate: pairing by row number is refused, pairing by time works.
TEST(Endoslam, RowsAtAnotherRateNeedTimePairing) {
  std::string csv = "tX,tY,tZ,rX,rY,rZ,rW,time(s)\n";
  for (int k = 0; k < 40; ++k) csv += UnityRow(k, 0, 1.0 / 60);
  const fs::path traj = MakeUnity("unity_60", {0, 1, 2, 10}, csv);
  datasets::ConvertOptions options = UnityOptions();
  try {
    datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, testing::TempDir("x") / "s",
                             options);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("endoslam.unity_pairing=time"), std::string::npos)
        << e.what();
  }
  options.endoslam.unity_pairing = datasets::UnityPairing::kTime;
  const fs::path out = testing::TempDir("unity_60_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, options);
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), 4u);
  const int frames[] = {0, 1, 2, 10};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(seq.groundtruth()[i].world_from_cam.translation().x(), 2.0 * frames[i], 1e-12);
  }
}

TEST(Endoslam, ConstantRotationWhileMovingIsReported) {
  std::string csv = "tX,tY,tZ,rX,rY,rZ,rW,time(s)\n";
  for (int k = 0; k < 150; ++k)
    csv += Str(Num(0.01 * k), ",0,0,0,0.2,0,0.9797958971132712,", Num(kUnityDt * k), "\n");
  const fs::path traj = MakeUnity("unity_const", {0, 1, 149}, csv);
  const fs::path out = testing::TempDir("unity_const_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, UnityOptions());
  EXPECT_NE(SourceYaml(out).find("rows 0..149 (150 rows) keep exactly the same rotation"),
            std::string::npos)
      << SourceYaml(out);
}

// UnityCam/Calibration/cam.txt (9 comma-separated numbers, a 3x3 K) one level above the organ.
TEST(Endoslam, UnityCalibrationFileOneLevelUp) {
  std::string csv = "tX,tY,tZ,rX,rY,rZ,rW,time(s)\n" + UnityRow(0, 0, kUnityDt);
  const fs::path traj = MakeUnity("unity_cam", {0}, csv);
  testing::WriteText(traj.parent_path() / "Calibration/cam.txt",
                     "156.04,0,178.56,0,155.75,181.80,0,0,1\n");
  const fs::path out = testing::TempDir("unity_cam_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kEndoslam, traj, out, {});
  const io::Intrinsics in = io::Sequence::Open(out).intrinsics();
  EXPECT_DOUBLE_EQ(in.fx, 156.04);
  EXPECT_DOUBLE_EQ(in.fy, 155.75);
  EXPECT_DOUBLE_EQ(in.cx, 178.56);
  EXPECT_DOUBLE_EQ(in.cy, 181.80);
}

}  // namespace
}  // namespace bodyslam
