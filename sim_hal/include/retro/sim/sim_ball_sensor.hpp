#pragma once
// The simulated ball camera (retro::hal::BallSensor): frames at rate_hz, each exposed at a known instant,
// delivered latency_s later, with Gaussian position noise, dropped frames (sequence gaps) and outliers,
// all drawn from the run's SimRandom. The ball is visible from its release on (flying, caught, landed);
// frames before the release carry valid = false.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>

#include "retro/hal/ball_sensor.hpp"
#include "retro/sim/plant.hpp"
#include "retro/sim/sim_random.hpp"

namespace retro::sim {

struct CameraConfig {
  double rate_hz = 100.0;              // frames per second (60..120 for the usual cameras)
  double latency_s = 0.015;            // exposure to delivery, s
  double noise_std_m = 0.002;          // per-axis Gaussian noise, m
  double dropout_probability = 0.02;   // a frame is lost (never delivered)
  double outlier_probability = 0.005;  // a delivered frame is off by N(0, outlier_std_m) per axis
  double outlier_std_m = 0.3;
  double freshness_limit_s = 0.1;      // read() says stale when nothing arrived for this long
  double first_exposure_s = 0.0;       // time of frame 0
  std::size_t queue_capacity = 256;    // undelivered/unread frames kept; older ones are dropped
};

[[nodiscard]] std::string validate_config(const CameraConfig& c);

class SimBallSensor final : public retro::hal::BallSensor {
 public:
  SimBallSensor(SimRandom& rng, const CameraConfig& config = {});

  // hal::BallSensor
  retro::hal::Status read(retro::hal::BallObservation* out, std::size_t capacity, std::size_t& count) noexcept override;
  [[nodiscard]] std::uint64_t dropped() const noexcept override { return dropped_; }

  // Runner side.
  void reset() noexcept;
  [[nodiscard]] retro::hal::Nanoseconds next_exposure() const noexcept;
  // Expose frame `next_exposure()` on the plant state at that instant (the runner advanced the plant
  // there). RNG draws per frame, in order: dropout (1 uniform); if kept and the ball is visible: outlier
  // (1 uniform) and 3 normals.
  void capture(const PlantState& truth) noexcept;
  // Make frames whose delivery time is <= now readable.
  void deliver(retro::hal::Nanoseconds now) noexcept;
  // The newest delivered frame (for the trace); sequence 0 / valid false before the first.
  [[nodiscard]] const retro::hal::BallObservation& latest() const noexcept { return latest_; }
  [[nodiscard]] bool has_latest() const noexcept { return has_latest_; }
  [[nodiscard]] const CameraConfig& config() const noexcept { return config_; }

 private:
  struct Pending {
    retro::hal::Nanoseconds arrival;
    retro::hal::BallObservation obs;
  };
  SimRandom& rng_;
  CameraConfig config_;
  std::uint32_t next_frame_ = 0;
  std::deque<Pending> in_flight_;
  std::deque<retro::hal::BallObservation> ready_;
  retro::hal::BallObservation latest_{};
  bool has_latest_ = false;
  retro::hal::Nanoseconds last_arrival_ = 0;
  retro::hal::Nanoseconds now_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace retro::sim
