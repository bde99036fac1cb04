// Video files through OpenCV's videoio (FFmpeg backend on Debian).
#pragma once

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>

namespace cv {
class VideoCapture;
class VideoWriter;
}  // namespace cv

namespace bodyslam::io {

class VideoReader {
 public:
  // Opens the file; Error naming it when it is missing or no backend can open it.
  // frame_count() is counted exactly (by decoding the stream once) when the container's
  // CAP_PROP_FRAME_COUNT is missing or disagrees with what can be decoded.
  explicit VideoReader(const std::filesystem::path& path);
  ~VideoReader();
  VideoReader(VideoReader&&) noexcept;
  VideoReader& operator=(VideoReader&&) noexcept;

  int frame_count() const { return frame_count_; }
  double fps() const { return fps_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const std::filesystem::path& path() const { return path_; }

  // Frame `index` (0-based) as CV_8UC3 BGR. Sequential reads decode forward; any other index seeks
  // (decoding forward from the start when the backend's seek is not frame-accurate). Throws
  // Error "video.mp4: cannot decode frame 17" (and for indices out of range).
  cv::Mat Read(int index);

 private:
  void Reopen();
  std::filesystem::path path_;
  std::unique_ptr<cv::VideoCapture> capture_;
  int frame_count_ = 0;
  double fps_ = 0;
  int width_ = 0, height_ = 0;
  int next_index_ = 0;  // index of the frame the next capture_->read() returns
};

class VideoWriter {
 public:
  // mp4 via fourcc 'mp4v' (other containers by extension with the same fourcc). Frames go to a
  // temporary file beside `path`, renamed to `path` by Close(); a writer destroyed without
  // Close() removes the temporary. Error naming the path when no encoder opens.
  VideoWriter(const std::filesystem::path& path, double fps, cv::Size size);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // CV_8UC3 BGR of exactly `size`; Error otherwise.
  void Write(const cv::Mat& bgr);
  void Close();
  int frames_written() const { return frames_written_; }

 private:
  std::filesystem::path path_, temp_path_;
  cv::Size size_;
  std::unique_ptr<cv::VideoWriter> writer_;
  int frames_written_ = 0;
  bool closed_ = false;
};

}  // namespace bodyslam::io
