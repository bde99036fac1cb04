#include "bodyslam/slam/loop/depth_writer.h"

#include "bodyslam/core/error.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/io/image_io.h"

namespace bodyslam::slam {

DepthWriter::DepthWriter(double depth_unit_m, size_t capacity)
    : unit_(depth_unit_m), capacity_(capacity < 1 ? 1 : capacity), thread_([this] { Run(); }) {}

DepthWriter::~DepthWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  not_empty_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void DepthWriter::RethrowIfFailed() {
  if (error_) {
    std::exception_ptr e = error_;
    error_ = nullptr;  // reported once
    std::rethrow_exception(e);
  }
}

void DepthWriter::Push(const std::filesystem::path& path, const cv::Mat& depth_m) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (stop_) throw Error(Str(path.string(), ": DepthWriter::Push after Finish"));
  not_full_.wait(lock, [this] { return queue_.size() < capacity_ || error_; });
  RethrowIfFailed();
  queue_.push_back({path, depth_m});
  lock.unlock();
  not_empty_.notify_one();
}

void DepthWriter::Finish() {
  std::unique_lock<std::mutex> lock(mutex_);
  not_full_.wait(lock, [this] { return (queue_.empty() && !busy_) || error_; });
  stop_ = true;
  lock.unlock();
  not_empty_.notify_all();
  if (thread_.joinable()) thread_.join();
  lock.lock();
  RethrowIfFailed();
}

void DepthWriter::Run() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    not_empty_.wait(lock, [this] { return !queue_.empty() || stop_; });
    if (queue_.empty()) return;  // stopped and drained
    Item item = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    lock.unlock();
    std::exception_ptr failure;
    Stopwatch watch;
    try {
      io::WriteDepthPng(item.path, item.depth, unit_);
    } catch (...) {
      failure = std::current_exception();
    }
    const double seconds = watch.Seconds();
    lock.lock();
    busy_ = false;
    write_seconds_ += seconds;
    if (failure) {
      if (!error_) error_ = failure;
      queue_.clear();  // the run fails: the rest is not written
    } else {
      ++written_;
    }
    not_full_.notify_all();
  }
}

double DepthWriter::write_seconds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return write_seconds_;
}

size_t DepthWriter::written() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return written_;
}

}  // namespace bodyslam::slam
