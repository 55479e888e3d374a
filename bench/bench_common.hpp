// Clocks the benchmarks share (header only: every bench/<name>.cpp is an executable of its own).
#pragma once

#include <algorithm>
#include <chrono>
#include <ctime>
#include <functional>
#include <vector>

namespace bench {

// CPU time used so far: CLOCK_PROCESS_CPUTIME_ID by all of this process's threads,
// CLOCK_THREAD_CPUTIME_ID by the calling thread.
inline timespec cpu_time(clockid_t clock = CLOCK_PROCESS_CPUTIME_ID) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return ts;
}
inline double cpu_s(clockid_t clock = CLOCK_PROCESS_CPUTIME_ID) {
  const timespec ts = cpu_time(clock);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}
inline double cpu_ms(clockid_t clock = CLOCK_PROCESS_CPUTIME_ID) {
  const timespec ts = cpu_time(clock);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// Seconds on the system clock (comparable across processes) and on the steady clock.
inline double wall_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
inline double steady_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Process CPU-ms per call of f, over the n calls f(0) .. f(n - 1).
inline double cpu_ms_per_call(int n, const std::function<void(int)>& f) {
  const double t0 = cpu_ms();
  for (int i = 0; i < n; ++i) f(i);
  return (cpu_ms() - t0) / n;
}

// Runs the functions interleaved, `reps` rounds of one call each, and returns each one's median
// CPU-ms of the calling thread: interleaving and medians keep other jobs on the machine from
// favouring one side. Only for single-threaded work.
inline std::vector<double> race(const std::vector<std::function<void()>>& fns, int reps) {
  std::vector<std::vector<double>> t(fns.size());
  for (int r = 0; r < reps; ++r)
    for (size_t i = 0; i < fns.size(); ++i) {
      const double t0 = cpu_ms(CLOCK_THREAD_CPUTIME_ID);
      fns[i]();
      t[i].push_back(cpu_ms(CLOCK_THREAD_CPUTIME_ID) - t0);
    }
  std::vector<double> medians;
  for (auto& v : t) {
    std::sort(v.begin(), v.end());
    medians.push_back(v.empty() ? 0.0 : v[v.size() / 2]);
  }
  return medians;
}

}  // namespace bench
