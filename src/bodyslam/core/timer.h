// Wall-clock timing of named stages (`timing.json`) and a console progress bar.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>

namespace bodyslam {

class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}
  void Restart() { start_ = Clock::now(); }
  double Seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

// Accumulates seconds per stage name; `Scoped` adds the lifetime of a scope to a stage.
class StageTimer {
 public:
  void Add(const std::string& stage, double seconds, int64_t count = 1);
  double TotalSeconds(const std::string& stage) const;
  int64_t Count(const std::string& stage) const;
  const std::map<std::string, std::pair<double, int64_t>>& stages() const { return stages_; }

  class Scoped {
   public:
    Scoped(StageTimer& timer, std::string stage) : timer_(timer), stage_(std::move(stage)) {}
    ~Scoped() { timer_.Add(stage_, watch_.Seconds()); }

   private:
    StageTimer& timer_;
    std::string stage_;
    Stopwatch watch_;
  };

 private:
  std::map<std::string, std::pair<double, int64_t>> stages_;
};

// A one-line progress bar on stderr: `label [=====>    ] 120/400 3.2 it/s ETA 01:27 extra`.
// Redraws at most every 0.2 s; prints plain lines when stderr is not a terminal. `start`: the count
// already done when the bar starts (a resumed run), so the rate and ETA count only this run's.
class ProgressBar {
 public:
  ProgressBar(std::string label, int64_t total, int64_t start = 0);
  void Update(int64_t done, const std::string& extra = "");
  void Finish(const std::string& extra = "");

 private:
  std::string label_;
  int64_t total_;
  int64_t start_;
  Stopwatch watch_;
  double last_draw_ = -1.0;
  bool tty_;
};

}  // namespace bodyslam
