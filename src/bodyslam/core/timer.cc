#include "bodyslam/core/timer.h"

#include <unistd.h>

#include <cstdio>

namespace bodyslam {

void StageTimer::Add(const std::string& stage, double seconds, int64_t count) {
  auto& entry = stages_[stage];
  entry.first += seconds;
  entry.second += count;
}

double StageTimer::TotalSeconds(const std::string& stage) const {
  const auto it = stages_.find(stage);
  return it == stages_.end() ? 0.0 : it->second.first;
}

int64_t StageTimer::Count(const std::string& stage) const {
  const auto it = stages_.find(stage);
  return it == stages_.end() ? 0 : it->second.second;
}

ProgressBar::ProgressBar(std::string label, int64_t total, int64_t start)
    : label_(std::move(label)), total_(total), start_(start), tty_(::isatty(STDERR_FILENO)) {}

void ProgressBar::Update(int64_t done, const std::string& extra) {
  const double now = watch_.Seconds();
  const bool final = done >= total_;
  const double min_interval = tty_ ? 0.2 : 5.0;
  if (!final && last_draw_ >= 0 && now - last_draw_ < min_interval) return;
  last_draw_ = now;
  const double rate = now > 0 ? static_cast<double>(done - start_) / now : 0.0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0.0;
  const int width = 24;
  const int filled = total_ > 0 ? static_cast<int>(width * done / total_) : 0;
  std::string bar(width, ' ');
  for (int i = 0; i < filled && i < width; ++i) bar[i] = '=';
  if (filled < width) bar[filled] = '>';
  const int eta_s = static_cast<int>(eta);
  std::fprintf(stderr, "%s%s [%s] %lld/%lld %.2f it/s ETA %02d:%02d %s%s", tty_ ? "\r" : "",
               label_.c_str(), bar.c_str(), static_cast<long long>(done),
               static_cast<long long>(total_), rate, eta_s / 60, eta_s % 60, extra.c_str(),
               tty_ ? "\x1b[K" : "\n");
  std::fflush(stderr);
}

void ProgressBar::Finish(const std::string& extra) {
  last_draw_ = -1;
  Update(total_, extra);
  if (tty_) std::fprintf(stderr, "\n");
}

}  // namespace bodyslam
