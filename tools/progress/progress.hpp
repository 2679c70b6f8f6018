#pragma once
// Progress of a long run on stderr, and a graceful stop on SIGINT/SIGTERM.
//  - ProgressBar draws "label [####    ] 42% 1.2e5/3.0e5 ETA 0:01:13" on stderr, only
//    when stderr is a terminal (isatty), at most every 0.2 s; logs and pipes get nothing.
//  - StopSignal installs handlers that only set a flag (async-signal-safe); the run loop
//    polls stop_requested(), writes its checkpoint and exits with exit_code() = 128 + signal
//    (130 for SIGINT, 143 for SIGTERM). The previous handlers are restored on destruction.
#include <chrono>
#include <csignal>
#include <string>

namespace graincal::tools {

class ProgressBar {
 public:
  ProgressBar(std::string label, double total, bool force_enabled = false);
  ~ProgressBar();  // finishes the line if anything was drawn
  void update(double done, const std::string& note = "");
  bool enabled() const { return enabled_; }
  // Formats seconds as h:mm:ss (exposed for tests).
  static std::string format_duration(double seconds);

 private:
  std::string label_;
  double total_;
  bool enabled_, drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

class StopSignal {
 public:
  StopSignal();   // installs SIGINT and SIGTERM handlers
  ~StopSignal();  // restores the previous ones
  StopSignal(const StopSignal&) = delete;
  StopSignal& operator=(const StopSignal&) = delete;
  static bool stop_requested();
  static int signal_number();  // 0 when none arrived
  static int exit_code();      // 128 + signal, 0 when none arrived
  static void reset();         // for tests
};

}  // namespace graincal::tools
