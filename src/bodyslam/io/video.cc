#include "bodyslam/io/video.h"

#include <unistd.h>

#include <opencv2/videoio.hpp>
#include <system_error>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"

namespace bodyslam::io {
namespace {

// Forward gaps up to this many frames are decoded instead of seeking (cheaper than a seek to the
// previous keyframe for short gaps, and exact by construction).
constexpr int kMaxForwardDecode = 16;

}  // namespace

VideoReader::VideoReader(const std::filesystem::path& path) : path_(path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw Error(Str(path.string(), ": video file does not exist"));
  }
  Reopen();
  fps_ = capture_->get(cv::CAP_PROP_FPS);
  width_ = static_cast<int>(capture_->get(cv::CAP_PROP_FRAME_WIDTH));
  height_ = static_cast<int>(capture_->get(cv::CAP_PROP_FRAME_HEIGHT));
  if (!(fps_ > 0)) {
    log::Warn(path.string(), ": the container reports no frame rate; assuming 30 fps");
    fps_ = 30.0;
  }

  // CAP_PROP_FRAME_COUNT comes from the container (duration * fps or the stream header) and can be
  // off. Verify it: the last reported frame must decode and nothing may follow it. Otherwise count
  // by decoding the whole stream once.
  const double reported = capture_->get(cv::CAP_PROP_FRAME_COUNT);
  bool verified = false;
  if (reported >= 1 && reported < 1e9) {
    const int n = static_cast<int>(reported + 0.5);
    cv::Mat frame;
    if (capture_->set(cv::CAP_PROP_POS_FRAMES, n - 1) && capture_->read(frame) && !frame.empty()) {
      cv::Mat extra;
      verified = !capture_->read(extra) || extra.empty();
    }
    if (verified) frame_count_ = n;
    Reopen();
  }
  if (!verified) {
    int n = 0;
    while (capture_->grab()) ++n;
    if (reported > 0 && n != static_cast<int>(reported + 0.5)) {
      log::Debug(path.string(), ": container reports ", reported, " frames, decoded ", n);
    }
    frame_count_ = n;
    Reopen();
  }
  if (frame_count_ == 0) throw Error(Str(path.string(), ": video has no decodable frames"));
}

VideoReader::~VideoReader() = default;
VideoReader::VideoReader(VideoReader&&) noexcept = default;
VideoReader& VideoReader::operator=(VideoReader&&) noexcept = default;

void VideoReader::Reopen() {
  capture_ = std::make_unique<cv::VideoCapture>();
  bool opened = false;
  try {
    // FFmpeg first (it reads mp4/avi/mkv and reports frame counts); any other backend after.
    opened = capture_->open(path_.string(), cv::CAP_FFMPEG) ||
             capture_->open(path_.string(), cv::CAP_ANY);
  } catch (const cv::Exception& e) {
    throw Error(Str(path_.string(), ": cannot open video (", e.what(), ")"));
  }
  if (!opened || !capture_->isOpened()) {
    throw Error(Str(path_.string(), ": cannot open video (no OpenCV backend can read it)"));
  }
  next_index_ = 0;
}

cv::Mat VideoReader::Read(int index) {
  if (index < 0 || index >= frame_count_) {
    throw Error(Str(path_.string(), ": frame ", index, " out of range (the video has ",
                    frame_count_, " frames)"));
  }
  const auto fail = [&]() {
    // Leave the capture in a known state for the next call.
    try {
      Reopen();
    } catch (const Error&) {
    }
    return Error(Str(path_.string(), ": cannot decode frame ", index));
  };
  if (index < next_index_ || index - next_index_ > kMaxForwardDecode) {
    if (!capture_->set(cv::CAP_PROP_POS_FRAMES, index)) throw fail();
    next_index_ = index;
  }
  while (next_index_ < index) {
    if (!capture_->grab()) throw fail();
    ++next_index_;
  }
  cv::Mat frame;
  if (!capture_->read(frame) || frame.empty()) throw fail();
  ++next_index_;
  if (frame.type() != CV_8UC3) {
    throw Error(Str(path_.string(), ": frame ", index, " decoded to an unexpected pixel type"));
  }
  return frame;
}

VideoWriter::VideoWriter(const std::filesystem::path& path, double fps, cv::Size size)
    : path_(path), size_(size) {
  if (!(fps > 0)) throw Error(Str(path.string(), ": video fps must be > 0, got ", fps));
  if (size.width <= 0 || size.height <= 0) {
    throw Error(
        Str(path.string(), ": video size must be positive, got ", size.width, "x", size.height));
  }
  // Same folder (so the final rename is atomic) and same extension (FFmpeg picks the container
  // from it).
  temp_path_ = path.parent_path() /
               Str(".", path.stem().string(), ".tmp", ::getpid(), path.extension().string());
  writer_ = std::make_unique<cv::VideoWriter>();
  bool opened = false;
  try {
    opened = writer_->open(temp_path_.string(), cv::CAP_FFMPEG,
                           cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, size, true);
  } catch (const cv::Exception& e) {
    throw Error(Str(path.string(), ": cannot open video writer (", e.what(), ")"));
  }
  if (!opened || !writer_->isOpened()) {
    std::error_code ec;
    std::filesystem::remove(temp_path_, ec);
    throw Error(Str(path.string(), ": cannot open a video writer (fourcc mp4v)"));
  }
}

VideoWriter::~VideoWriter() {
  if (!closed_) {
    if (writer_) writer_->release();
    std::error_code ec;
    std::filesystem::remove(temp_path_, ec);
  }
}

void VideoWriter::Write(const cv::Mat& bgr) {
  if (closed_) throw Error(Str(path_.string(), ": write after Close()"));
  if (bgr.type() != CV_8UC3 || bgr.size() != size_) {
    throw Error(Str(path_.string(), ": frame ", frames_written_, " must be CV_8UC3 of ",
                    size_.width, "x", size_.height, ", got ", bgr.cols, "x", bgr.rows, " with ",
                    bgr.channels(), " channel(s)"));
  }
  writer_->write(bgr);
  ++frames_written_;
}

void VideoWriter::Close() {
  if (closed_) return;
  writer_->release();
  closed_ = true;
  std::error_code ec;
  if (frames_written_ == 0) {
    std::filesystem::remove(temp_path_, ec);
    throw Error(Str(path_.string(), ": no frames were written"));
  }
  std::filesystem::rename(temp_path_, path_, ec);
  if (ec) {
    std::filesystem::remove(temp_path_, ec);
    throw Error(Str(path_.string(), ": cannot move the finished video into place: ", ec.message()));
  }
}

}  // namespace bodyslam::io
