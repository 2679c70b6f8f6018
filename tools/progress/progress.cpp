#include "tools/progress/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace graincal::tools {
namespace {
volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_stop_signal(int sig) { g_signal = sig; }
struct sigaction g_old_int, g_old_term;
}  // namespace

ProgressBar::ProgressBar(std::string label, double total, bool force_enabled)
    : label_(std::move(label)), total_(total),
      enabled_(force_enabled || isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()), last_draw_() {}

ProgressBar::~ProgressBar() {
  if (drawn_) std::fputc('\n', stderr);
}

std::string ProgressBar::format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const long s = std::lround(seconds);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

void ProgressBar::update(double done, const std::string& note) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  const bool last = done >= total_;
  if (drawn_ && !last && now - last_draw_ < std::chrono::milliseconds(200)) return;
  last_draw_ = now;
  drawn_ = true;
  const double frac = total_ > 0 ? std::min(1.0, std::max(0.0, done / total_)) : 1.0;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double eta = frac > 0 ? elapsed * (1 - frac) / frac : NAN;
  constexpr int width = 30;
  std::string bar(static_cast<std::size_t>(frac * width), '#');
  bar.resize(width, ' ');
  std::fprintf(stderr, "\r%s [%s] %3.0f%% %.3g/%.3g ETA %s %s\x1b[K", label_.c_str(), bar.c_str(),
               100 * frac, done, total_, format_duration(eta).c_str(), note.c_str());
  std::fflush(stderr);
}

StopSignal::StopSignal() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking call returns so the loop can see the flag
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
}

StopSignal::~StopSignal() {
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

bool StopSignal::stop_requested() { return g_signal != 0; }
int StopSignal::signal_number() { return g_signal; }
int StopSignal::exit_code() { return g_signal ? 128 + g_signal : 0; }
void StopSignal::reset() { g_signal = 0; }

}  // namespace graincal::tools
