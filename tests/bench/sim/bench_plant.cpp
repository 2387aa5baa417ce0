// Real-time factor (simulated seconds per CPU second) of the plant at the 1 kHz control rate.
//   build-sim/tests/bench/sim/bench_sim_plant
// Counters: rtf = simulated s / CPU s; vs_default = rtf / rtf of the default configuration measured in
// the same run (the baseline); steps_per_ms, rhs_per_ms = CVODE work per control period.
#include <benchmark/benchmark.h>

#include <cmath>
#include <ctime>

#include "retro/sim/ball_throw.hpp"
#include "retro/sim/lockstep_runner.hpp"
#include "retro/sim/sim_random.hpp"

namespace {

using retro::sim::DriveMode;
using retro::sim::JointVector;
using retro::sim::Plant;
using retro::sim::PlantConfig;

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// A throw that passes beside the moving arm (no catch, so that runs at different tolerances stay
// comparable), landing after about 0.95 s.
retro::sim::BallThrow a_throw() {
  retro::sim::ThrowDistribution d;
  d.release_min_m = d.release_max_m = Eigen::Vector3d(3.0, 0.0, 1.3);
  d.target_min_m = d.target_max_m = Eigen::Vector3d(0.5, -0.6, 0.45);
  d.flight_time_min_s = d.flight_time_max_s = 0.9;
  d.release_time_s = 0.02;
  retro::sim::SimRandom rng(3);
  return retro::sim::sample_throw(d, retro::sim::BallConfig{}, rng);
}

// Per-joint PD gains that are stable for a 1 kHz discrete loop on the Panda's light wrist joints.
JointVector kp() { return (JointVector() << 300, 300, 300, 300, 100, 50, 20).finished(); }
JointVector kd() { return (JointVector() << 30, 30, 30, 30, 10, 5, 2).finished(); }

struct Figures {
  JointVector q_end = JointVector::Zero();
  Eigen::Vector3d ball_end = Eigen::Vector3d::Zero();
  double rtf = 0.0;
  double steps_per_ms = 0.0;
  double rhs_per_ms = 0.0;
};

// One simulated second of the arm tracking a moving joint target in torque mode (PD + gravity computed
// by the "controller" at 1 kHz from the true state) while a ball flies.
Figures one_second(const PlantConfig& cfg, DriveMode mode) {
  Plant plant(cfg);
  const JointVector q0 = retro::sim::panda_ready_pose();
  (void)plant.reset(q0, JointVector::Zero(), plant.gravity_torque(q0));
  (void)plant.set_drive_mode(mode);
  (void)plant.set_throw(a_throw());
  const double t0 = cpu_seconds();
  for (int k = 0; k < 1000; ++k) {
    const double t = 1e-3 * k;
    JointVector target = q0;
    target(0) += 0.3 * std::sin(3.0 * t);
    target(3) += 0.2 * std::sin(2.0 * t);
    const auto& s = plant.state();
    if (mode == DriveMode::torque) {
      (void)plant.set_command(plant.gravity_torque(s.q) + kp().cwiseProduct(target - s.q) - kd().cwiseProduct(s.qd));
    } else {
      (void)plant.set_command(target);
    }
    if (plant.advance_to(t + 1e-3) != retro::sim::PlantStatus::ok) return {};
  }
  const double cpu = cpu_seconds() - t0;
  Figures f;
  f.q_end = plant.state().q;
  f.ball_end = plant.state().ball_position_m;
  f.rtf = 1.0 / cpu;
  f.steps_per_ms = static_cast<double>(plant.stats().steps) / 1000.0;
  f.rhs_per_ms = static_cast<double>(plant.stats().rhs_evaluations) / 1000.0;
  return f;
}

double baseline_rtf() {
  static const double rtf = [] {
    double best = 0.0;
    for (int i = 0; i < 3; ++i) best = std::max(best, one_second(PlantConfig{}, DriveMode::torque).rtf);
    return best;
  }();
  return rtf;
}

PlantConfig with_tolerance(PlantConfig cfg, double rtol) {
  cfg.integrator.relative_tolerance = rtol;
  cfg.integrator.absolute_tolerance = rtol / 100.0;
  cfg.integrator.absolute_tolerance_velocity = rtol;
  return cfg;
}

void report(benchmark::State& state, const PlantConfig& cfg, DriveMode mode) {
  const double base = baseline_rtf();
  // Accuracy against a tight-tolerance run of the same configuration.
  const Figures ref = one_second(with_tolerance(cfg, 1e-11), mode);
  Figures sum;
  int n = 0;
  for (auto _ : state) {
    const Figures f = one_second(cfg, mode);
    sum.rtf += f.rtf;
    sum.steps_per_ms = f.steps_per_ms;
    sum.rhs_per_ms = f.rhs_per_ms;
    sum.q_end = f.q_end;
    sum.ball_end = f.ball_end;
    ++n;
  }
  const double rtf = sum.rtf / n;
  state.counters["rtf"] = rtf;
  state.counters["vs_default"] = rtf / base;
  state.counters["steps_per_ms"] = sum.steps_per_ms;
  state.counters["rhs_per_ms"] = sum.rhs_per_ms;
  state.counters["q_err_rad"] = (sum.q_end - ref.q_end).cwiseAbs().maxCoeff();
  state.counters["ball_err_m"] = (sum.ball_end - ref.ball_end).norm();
}

// Argument: -log10 of the relative tolerance (absolute tolerances scale with it: atol = rtol / 100,
// atol_velocity = rtol).
void BM_PlantTorqueMode_Tolerance(benchmark::State& state) {
  report(state, with_tolerance({}, std::pow(10.0, -static_cast<double>(state.range(0)))), DriveMode::torque);
}
BENCHMARK(BM_PlantTorqueMode_Tolerance)->Arg(4)->Arg(5)->Arg(6)->Arg(7)->Arg(8)->Unit(benchmark::kMillisecond);

void BM_PlantTorqueMode_AnalyticJacobian(benchmark::State& state) {
  PlantConfig cfg;
  cfg.integrator.jacobian = retro::sim::JacobianKind::analytic;
  report(state, cfg, DriveMode::torque);
}
BENCHMARK(BM_PlantTorqueMode_AnalyticJacobian)->Unit(benchmark::kMillisecond);

// Arguments: max relative change of gamma before the Newton matrix is refactored (percent), and the
// refactor frequency in steps.
void BM_PlantTorqueMode_NewtonMatrixReuse(benchmark::State& state) {
  PlantConfig cfg;
  cfg.integrator.newton_matrix_max_delta_gamma = 0.01 * static_cast<double>(state.range(0));
  cfg.integrator.newton_matrix_frequency = state.range(1);
  report(state, cfg, DriveMode::torque);
}
BENCHMARK(BM_PlantTorqueMode_NewtonMatrixReuse)->Args({30, 20})->Args({90, 20})->Args({30, 100})
    ->Unit(benchmark::kMillisecond);

// Argument: drive loop rate in Hz.
void BM_PlantPositionMode_DriveRate(benchmark::State& state) {
  PlantConfig cfg;
  cfg.actuator.drive_rate_hz = static_cast<double>(state.range(0));
  report(state, cfg, DriveMode::position);
}
BENCHMARK(BM_PlantPositionMode_DriveRate)->Arg(1000)->Arg(4000)->Unit(benchmark::kMillisecond);

// The whole lockstep loop: runner, simulated encoders/torque sensors, camera, a PD task through the HAL.
class PdTask final : public retro::hal::PeriodicTask {
 public:
  explicit PdTask(retro::sim::LockstepRunner& r) : r_(r) {}
  retro::hal::TickOutcome tick(retro::hal::Nanoseconds now) noexcept override {
    auto& arm = r_.arm();
    if (arm.state() == retro::hal::ArmState::disabled) (void)arm.enable(retro::hal::ControlMode::torque);
    retro::hal::JointState js;
    (void)arm.read(js);
    retro::hal::BallObservation obs[8];
    std::size_t n = 0;
    (void)r_.ball_sensor().read(obs, 8, n);
    if (arm.state() == retro::hal::ArmState::enabled) {
      const double t = 1e-9 * static_cast<double>(now);
      JointVector target = retro::sim::panda_ready_pose();
      target(0) += 0.3 * std::sin(3.0 * t);
      retro::hal::ArmCommand c;
      c.value = r_.plant().gravity_torque(js.q) + kp().cwiseProduct(target - js.q) - kd().cwiseProduct(js.qd);
      (void)arm.write(c);
    }
    return retro::hal::TickOutcome::running;
  }
  void on_abort() noexcept override {}

 private:
  retro::sim::LockstepRunner& r_;
};

void BM_LockstepRunnerFullLoop(benchmark::State& state) {
  const double base = baseline_rtf();
  double rtf_sum = 0.0;
  int n = 0;
  for (auto _ : state) {
    retro::sim::SimConfig sc;
    if (state.range(0) > 0) sc.plant = with_tolerance({}, std::pow(10.0, -static_cast<double>(state.range(0))));
    if (state.range(1) > 0) sc.plant.integrator.newton_matrix_max_delta_gamma = 0.01 * static_cast<double>(state.range(1));
    retro::sim::LockstepRunner runner(sc);
    (void)runner.reset(retro::sim::panda_ready_pose(), a_throw());
    PdTask task(runner);
    retro::sim::RunOptions o;
    o.duration_s = 1.0;
    o.stop_on_ball_floor = false;
    o.stop_on_catch = false;
    const double t0 = cpu_seconds();
    const auto r = runner.run(task, o);
    rtf_sum += r.end_time_s / (cpu_seconds() - t0);
    ++n;
    state.counters["steps_per_ms"] = static_cast<double>(r.stats.steps) / (1e3 * r.end_time_s);
    state.counters["rhs_per_ms"] = static_cast<double>(r.stats.rhs_evaluations) / (1e3 * r.end_time_s);
    state.counters["reinit"] = static_cast<double>(r.stats.reinitialisations);
  }
  state.counters["rtf"] = rtf_sum / n;
  state.counters["vs_default"] = rtf_sum / n / base;
}
// Arguments: -log10 rtol as above (0: the defaults), Newton matrix delta-gamma threshold in percent (0:
// the default).
BENCHMARK(BM_LockstepRunnerFullLoop)->Args({0, 0})->Args({0, 90})->Args({4, 0})->Args({6, 0})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
