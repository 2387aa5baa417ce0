#include "retro/sim/sim_ball_sensor.hpp"

#include <cmath>

namespace retro::sim {

using retro::hal::BallObservation;
using retro::hal::Nanoseconds;
using retro::hal::Status;

std::string validate_config(const CameraConfig& c) {
  auto prob = [](double p) { return std::isfinite(p) && p >= 0.0 && p <= 1.0; };
  if (!std::isfinite(c.rate_hz) || c.rate_hz <= 0.0 || c.rate_hz > 10000.0) return "camera.rate_hz must be in (0, 10000]";
  if (!std::isfinite(c.latency_s) || c.latency_s < 0.0) return "camera.latency_s must be >= 0";
  if (!std::isfinite(c.noise_std_m) || c.noise_std_m < 0.0) return "camera.noise_std_m must be >= 0";
  if (!prob(c.dropout_probability)) return "camera.dropout_probability must be in [0, 1]";
  if (!prob(c.outlier_probability)) return "camera.outlier_probability must be in [0, 1]";
  if (!std::isfinite(c.outlier_std_m) || c.outlier_std_m < 0.0) return "camera.outlier_std_m must be >= 0";
  if (!std::isfinite(c.freshness_limit_s) || c.freshness_limit_s <= 0.0) return "camera.freshness_limit_s must be > 0";
  if (!std::isfinite(c.first_exposure_s) || c.first_exposure_s < 0.0) return "camera.first_exposure_s must be >= 0";
  if (c.queue_capacity < 1) return "camera.queue_capacity must be >= 1";
  return {};
}

SimBallSensor::SimBallSensor(SimRandom& rng, const CameraConfig& config) : rng_(rng), config_(config) {}

void SimBallSensor::reset() noexcept {
  next_frame_ = 0;
  in_flight_.clear();
  ready_.clear();
  latest_ = {};
  has_latest_ = false;
  last_arrival_ = 0;
  now_ = 0;
  dropped_ = 0;
}

Nanoseconds SimBallSensor::next_exposure() const noexcept {
  return retro::hal::from_seconds(config_.first_exposure_s + static_cast<double>(next_frame_) / config_.rate_hz);
}

void SimBallSensor::capture(const PlantState& truth) noexcept {
  BallObservation obs;
  obs.stamp = next_exposure();
  obs.sequence = next_frame_;
  ++next_frame_;
  if (rng_.bernoulli(config_.dropout_probability)) return;  // lost frame: a sequence gap
  obs.valid = truth.ball_phase == BallPhase::flying || truth.ball_phase == BallPhase::caught ||
              truth.ball_phase == BallPhase::landed;
  if (obs.valid) {
    const bool outlier = rng_.bernoulli(config_.outlier_probability);
    const double sd = outlier ? config_.outlier_std_m : config_.noise_std_m;
    for (int i = 0; i < 3; ++i) obs.position_m(i) = truth.ball_position_m(i) + sd * rng_.normal();
  }
  try {
    in_flight_.push_back({obs.stamp + retro::hal::from_seconds(config_.latency_s), obs});
  } catch (...) {
    ++dropped_;
  }
}

void SimBallSensor::deliver(Nanoseconds now) noexcept {
  now_ = now;
  while (!in_flight_.empty() && in_flight_.front().arrival <= now) {
    const Pending p = in_flight_.front();
    in_flight_.pop_front();
    last_arrival_ = p.arrival;
    latest_ = p.obs;
    has_latest_ = true;
    try {
      ready_.push_back(p.obs);
    } catch (...) {
      ++dropped_;
    }
    while (ready_.size() > config_.queue_capacity) {
      ready_.pop_front();
      ++dropped_;
    }
  }
}

Status SimBallSensor::read(BallObservation* out, std::size_t capacity, std::size_t& count) noexcept {
  count = 0;
  if (ready_.empty()) {
    return (now_ - last_arrival_) > retro::hal::from_seconds(config_.freshness_limit_s) ? Status::stale
                                                                                        : Status::no_data;
  }
  if (out == nullptr || capacity == 0) return Status::invalid_argument;
  while (ready_.size() > capacity) {
    ready_.pop_front();
    ++dropped_;
  }
  for (const auto& o : ready_) out[count++] = o;
  ready_.clear();
  return Status::ok;
}

}  // namespace retro::sim
