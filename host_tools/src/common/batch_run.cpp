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

namespace {
constexpr const char* kRunFailed = "run_failed: ";
}  // namespace

ThrowSummary failed_run_summary(const BatchJob& job, const std::string& what) {
  ThrowSummary s;
  s.scenario = job.name;
  s.method = control::to_string(job.method);
  s.controller_state = "none";
  s.status = kRunFailed + what;
  return s;
}

bool is_failed_run(const ThrowSummary& s) { return s.status.rfind(kRunFailed, 0) == 0; }

std::size_t run_batch(const std::vector<BatchJob>& jobs, const BatchControl& control) {
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex result_mu;  // one on_result at a time
  std::mutex mu;
  std::condition_variable cv;
  auto stopped = [&] { return control.stop != nullptr && control.stop->load(); };
  auto worker = [&]() {
    for (;;) {
      if (stopped()) break;
      const std::size_t k = next.fetch_add(1);
      if (k >= jobs.size()) break;
      const BatchJob& j = jobs[k];
      ThrowSummary s;
      try {
        s = j.cfg == nullptr ? failed_run_summary(j, "no configuration")
                             : run_catch(*j.cfg, j.ball_throw, j.seed, j.method, j.name, nullptr);
      } catch (const std::exception& e) {
        s = failed_run_summary(j, e.what());
      } catch (...) {
        s = failed_run_summary(j, "unknown exception");
      }
      {
        std::lock_guard<std::mutex> lock(result_mu);
        control.on_result(k, std::move(s));
      }
      done.fetch_add(1);
      std::lock_guard<std::mutex> lock(mu);
      cv.notify_one();
    }
    std::lock_guard<std::mutex> lock(mu);
    cv.notify_one();
  };
  const unsigned n =
      std::max(1u, std::min<unsigned>(control.threads, static_cast<unsigned>(std::max<std::size_t>(jobs.size(), 1))));
  std::vector<std::thread> pool;
  pool.reserve(n);
  for (unsigned i = 0; i < n; ++i) pool.emplace_back(worker);
  {
    // until every job ended, or (stopped) every started job ended
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      const std::size_t d = done.load();
      if (d >= jobs.size() || (stopped() && d >= std::min(next.load(), jobs.size()))) break;
      cv.wait_for(lock, std::chrono::milliseconds(250));
      if (control.progress) control.progress(done.load());
    }
  }
  for (auto& t : pool) t.join();
  if (control.progress) control.progress(done.load());
  return done.load();
}

std::string run_batch(const std::vector<BatchJob>& jobs, unsigned threads, std::vector<ThrowSummary>& out) {
  out.assign(jobs.size(), ThrowSummary{});
  BatchControl c;
  c.threads = threads;
  c.on_result = [&](std::size_t k, ThrowSummary&& s) { out[k] = std::move(s); };
  (void)run_batch(jobs, c);
  for (std::size_t k = 0; k < out.size(); ++k)
    if (is_failed_run(out[k])) return jobs[k].name + ": " + out[k].status.substr(std::string(kRunFailed).size());
  return "";
}

}  // namespace retro::tools
