// Many simulated catches at once (see retro_tools/batch_run.hpp).
#include "retro_tools/batch_run.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <mutex>
#include <thread>

#include "retro/sim/sim_random.hpp"

namespace retro::tools {

std::vector<sim::BallThrow> random_throws(const CatchConfig& cfg, std::uint64_t seed, int n) {
  sim::SimRandom rng(seed);
  const sim::ThrowDistribution dist;
  std::vector<sim::BallThrow> out;
  for (int i = 0; i < n; ++i) out.push_back(sim::sample_throw(dist, cfg.sim.plant.ball, rng));
  return out;
}

std::string set_config_number(const std::string& source, const std::string& dotted_key, double value,
                              CatchConfig& cfg) {
  // "a.b.c" -> "a:\n  b:\n    c: value\n"
  std::string yaml, indent;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = dotted_key.find('.', start);
    const std::string part = dotted_key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (dot == std::string::npos) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.17g", value);
      yaml += indent + part + ": " + buf + "\n";
      break;
    }
    yaml += indent + part + ":\n";
    indent += "  ";
    start = dot + 1;
  }
  return parse_catch_config(yaml, source, cfg);
}

std::string run_batch(const std::vector<BatchJob>& jobs, unsigned threads, std::vector<ThrowSummary>& out,
                      const std::function<void(std::size_t, std::size_t, double)>& progress) {
  out.assign(jobs.size(), ThrowSummary{});
  std::vector<std::string> errors(jobs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex mu;
  std::condition_variable cv;
  auto worker = [&]() {
    for (;;) {
      const std::size_t k = next.fetch_add(1);
      if (k >= jobs.size()) break;
      const BatchJob& j = jobs[k];
      try {
        out[k] = run_catch(*j.cfg, j.ball_throw, j.seed, j.method, j.name, nullptr);
      } catch (const std::exception& e) {
        errors[k] = j.name + ": " + e.what();
      }
      done.fetch_add(1);
      std::lock_guard<std::mutex> lock(mu);
      cv.notify_one();
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed_s = [&]() { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  const unsigned n = std::max(1u, std::min<unsigned>(threads, static_cast<unsigned>(std::max<std::size_t>(jobs.size(), 1))));
  std::vector<std::thread> pool;
  pool.reserve(n);
  for (unsigned i = 0; i < n; ++i) pool.emplace_back(worker);
  {
    std::unique_lock<std::mutex> lock(mu);
    while (done.load() < jobs.size()) {
      cv.wait_for(lock, std::chrono::milliseconds(250));
      if (progress && done.load() < jobs.size()) progress(done.load(), jobs.size(), elapsed_s());
    }
  }
  for (auto& t : pool) t.join();
  if (progress) progress(jobs.size(), jobs.size(), elapsed_s());
  for (const auto& e : errors)
    if (!e.empty()) return e;
  return "";
}

}  // namespace retro::tools
