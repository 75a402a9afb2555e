// Sweeps, samples and steps of a recording, and the step averaging.
#include "magcal/sweep_data.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace magcal {

const char* ToString(Sweep sweep) {
  switch (sweep) {
    case Sweep::kX: return "x";
    case Sweep::kY: return "y";
    case Sweep::kZ: return "z";
    case Sweep::kNone: break;
  }
  return "none";
}

bool SweepFromString(const std::string& text, Sweep* sweep) {
  // The labels are one letter (ToString's); an upper-case one reads as its
  // lower case. A switch, not a lookup: the CSV reader calls this per row.
  if (text.size() != 1) return false;
  switch (text[0]) {
    case 'x': case 'X': *sweep = Sweep::kX; return true;
    case 'y': case 'Y': *sweep = Sweep::kY; return true;
    case 'z': case 'Z': *sweep = Sweep::kZ; return true;
    default: return false;
  }
}

int SweepIndex(Sweep sweep) {
  if (sweep == Sweep::kNone) {
    throw std::logic_error("SweepIndex: sweep has no axis");
  }
  return static_cast<int>(sweep);
}

void TurningAxes(Sweep axis, int* p, int* q) {
  const int k = SweepIndex(axis);
  *p = (k + 1) % 3;
  *q = (k + 2) % 3;
}

const char* ToString(DataKind kind) {
  return kind == DataKind::kTurntable ? "turntable" : "free_rotation";
}

Eigen::Vector3d Step::StandardError() const {
  if (count <= 0) return Eigen::Vector3d::Zero();
  return stddev / std::sqrt(static_cast<double>(count));
}

std::vector<Sweep> Dataset::SweepsPresent() const {
  bool seen[3] = {false, false, false};
  for (const Step& s : steps) {
    if (s.sweep != Sweep::kNone) seen[SweepIndex(s.sweep)] = true;
  }
  if (steps.empty()) {
    for (const Sample& s : samples) {
      if (s.sweep != Sweep::kNone) seen[SweepIndex(s.sweep)] = true;
    }
  }
  std::vector<Sweep> out;
  for (Sweep k : kAllSweeps) {
    if (seen[SweepIndex(k)]) out.push_back(k);
  }
  return out;
}

std::vector<Step> Dataset::StepsOf(Sweep sweep) const {
  std::vector<Step> out;
  for (const Step& s : steps) {
    if (s.sweep == sweep) out.push_back(s);
  }
  return out;
}

std::size_t Dataset::SampleCount() const {
  if (kind == DataKind::kFreeRotation) {
    return cells.empty() ? samples.size() : cells.sample_count;
  }
  std::size_t n = 0;
  for (const Step& s : steps) n += static_cast<std::size_t>(s.count);
  return n;
}

void StepAccumulator::Add(Sweep sweep, double angle_deg,
                          const Eigen::Vector3d& b, std::size_t line) {
  // A step that reaches INT_MAX samples is closed and a new one opened at
  // the same angle, so that Step::count cannot overflow.
  if (open_ && (current_.sweep != sweep || current_.angle_deg != angle_deg ||
                current_.count == std::numeric_limits<int>::max())) {
    Close();
  }
  if (!open_) {
    open_ = true;
    current_ = Step{};
    current_.sweep = sweep;
    current_.angle_deg = angle_deg;
    current_.first_line = line;
    m2_.setZero();
    // The step's readings are accumulated divided by a power of two near
    // its first reading (exact), so that the squared deviations neither
    // overflow near the largest double nor underflow near the smallest.
    const double largest = b.cwiseAbs().maxCoeff();
    exponent_ = largest > 0.0 && std::isfinite(largest) ? std::ilogb(largest) : 0;
  }
  // A reading far above the step's scale (a first reading of 0 or a tiny
  // one) moves the scale up to it, the mean and the sum of squares with it.
  const double size = b.cwiseAbs().maxCoeff();
  if (size > 0.0 && std::isfinite(size) && std::ilogb(size) > exponent_ + 64) {
    const int e = std::ilogb(size);
    for (int j = 0; j < 3; ++j) {
      current_.mean(j) = std::ldexp(current_.mean(j), exponent_ - e);
      m2_(j) = std::ldexp(m2_(j), 2 * (exponent_ - e));
    }
    exponent_ = e;
  }
  // Welford's update of mean and sum of squared deviations, scaled.
  ++current_.count;
  const Eigen::Vector3d x(std::ldexp(b(0), -exponent_), std::ldexp(b(1), -exponent_),
                          std::ldexp(b(2), -exponent_));
  const Eigen::Vector3d delta = x - current_.mean;
  current_.mean += delta / static_cast<double>(current_.count);
  m2_ += delta.cwiseProduct(x - current_.mean);
}

void StepAccumulator::Close() {
  if (!open_) return;
  if (current_.count > 1) {
    current_.stddev =
        (m2_ / static_cast<double>(current_.count - 1)).cwiseMax(0.0).cwiseSqrt();
  } else {
    current_.stddev.setZero();
  }
  for (int j = 0; j < 3; ++j) {
    current_.mean(j) = std::ldexp(current_.mean(j), exponent_);
    current_.stddev(j) = std::ldexp(current_.stddev(j), exponent_);
  }
  steps_.push_back(current_);
  open_ = false;
}

std::vector<Step> StepAccumulator::Finish() {
  Close();
  std::vector<Step> out;
  out.swap(steps_);
  return out;
}

NoiseEstimate EstimateStepNoise(const Dataset& data) {
  NoiseEstimate e;
  // The spreads divided by a power of two near the largest before they are
  // squared, so that the pooling neither overflows nor underflows.
  double largest = 0.0;
  for (const Step& s : data.steps) {
    if (s.count >= 2 && s.stddev.allFinite()) largest = std::max(largest, s.stddev.maxCoeff());
  }
  const int k = largest > 0.0 && std::isfinite(largest) ? std::ilogb(largest) : 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Step& s : data.steps) {
    if (s.count < 2) continue;
    // (n_s - 1) s_s^2 is the step's sum of squared deviations.
    const Eigen::Vector3d scaled(std::ldexp(s.stddev(0), -k), std::ldexp(s.stddev(1), -k),
                                 std::ldexp(s.stddev(2), -k));
    sum += static_cast<double>(s.count - 1) * scaled.cwiseAbs2();
    e.degrees_of_freedom += s.count - 1;
    ++e.steps_used;
  }
  if (e.degrees_of_freedom > 0) {
    e.per_channel = (sum / static_cast<double>(e.degrees_of_freedom)).cwiseSqrt();
    for (int j = 0; j < 3; ++j) e.per_channel(j) = std::ldexp(e.per_channel(j), k);
  }
  return e;
}

}  // namespace magcal
