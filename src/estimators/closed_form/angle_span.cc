// The angle a sweep covers when its steps are not in angle order.
#include "estimators/closed_form/angle_span.h"

#include <algorithm>
#include <cmath>

namespace magcal::internal {
namespace {

// The median of `v` (the upper one of an even count); 0 for none.
double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// a modulo 360, in [0, 360).
double OnCircle(double a) {
  const double p = std::fmod(a, 360.0);
  return p < 0.0 ? p + 360.0 : p;
}

// The successive differences of the angles taken on the circle, each in
// (-180, 180] deg, into *diffs; true when all non-zero ones have one sign
// (the angles turn one way round).
bool UnwrappedTurn(const std::vector<Step>& steps, std::vector<double>* diffs) {
  bool rises = false, falls = false;
  for (std::size_t i = 1; i < steps.size(); ++i) {
    double d = OnCircle(steps[i].angle_deg - steps[i - 1].angle_deg);
    if (d > 180.0) d -= 360.0;
    rises = rises || d > 0.0;
    falls = falls || d < 0.0;
    diffs->push_back(d);
  }
  return !(rises && falls);
}

// The span of the distinct angles without their order (see the header).
double SpanOfSet(const std::vector<Step>& steps) {
  std::vector<double> a;
  for (const Step& s : steps) a.push_back(s.angle_deg);
  std::sort(a.begin(), a.end());
  a.erase(std::unique(a.begin(), a.end()), a.end());
  std::vector<double> spacing;
  for (std::size_t i = 1; i < a.size(); ++i) spacing.push_back(a[i] - a[i - 1]);
  const double step = Median(spacing);
  const double range = a.back() - a.front();
  if (range + step > 360.0) return range + step;
  std::vector<double> p;
  for (double x : a) p.push_back(OnCircle(x));
  std::sort(p.begin(), p.end());
  double largest_gap = p.front() + 360.0 - p.back();
  for (std::size_t i = 1; i < p.size(); ++i) {
    largest_gap = std::max(largest_gap, p[i] - p[i - 1]);
  }
  return std::min(range, 360.0 - largest_gap) + step;
}

}  // namespace

bool AnglesMonotonic(const std::vector<Step>& steps) {
  bool rises = false, falls = false;
  for (std::size_t i = 1; i < steps.size(); ++i) {
    rises = rises || steps[i].angle_deg > steps[i - 1].angle_deg;
    falls = falls || steps[i].angle_deg < steps[i - 1].angle_deg;
  }
  return !(rises && falls);
}

double UnorderedSpanDeg(const std::vector<Step>& steps) {
  std::vector<double> diffs;
  if (!UnwrappedTurn(steps, &diffs)) return SpanOfSet(steps);
  double turned = 0.0;
  std::vector<double> magnitudes;
  for (double d : diffs) {
    turned += d;
    magnitudes.push_back(std::abs(d));
  }
  return std::abs(turned) + Median(magnitudes);
}

}  // namespace magcal::internal
