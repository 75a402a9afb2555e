// Direction cells of free-rotation readings (magcal/direction_cells.h).
#include "magcal/direction_cells.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "internal/enum_table.h"

namespace magcal {
namespace {

// Cell coordinates are clamped here: a reading this many cells from the
// centre is an outlier, and all such share the outermost cells.
constexpr double kMaxCoordinate = 4.0e18;

// Chan et al.'s exact merge of two cells' moments into *a.
void Merge(const DirectionCell& b, DirectionCell* a) {
  if (b.count == 0) return;
  if (a->count == 0) {
    *a = b;
    return;
  }
  const double na = static_cast<double>(a->count), nb = static_cast<double>(b.count);
  const double n = na + nb;
  const Eigen::Vector3d d = b.mean - a->mean;
  a->mean += d * (nb / n);
  a->scatter += b.scatter + d * d.transpose() * (na * nb / n);
  a->count += b.count;
}

std::int64_t FloorDiv2(std::int64_t k) { return k >= 0 ? k / 2 : -((-k + 1) / 2); }

constexpr internal::EnumName<Binning> kBinningNames[] = {
    {Binning::kAuto, "auto"},
    {Binning::kOn, "on"},
    {Binning::kOff, "off"},
};

}  // namespace

const char* ToString(Binning binning) {
  return internal::NameOf(binning, kBinningNames);
}

bool BinningFromString(const std::string& text, Binning* binning) {
  return internal::ValueOf(text, kBinningNames, binning);
}

bool DirectionBinOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(cell_fraction > 0.0) || !std::isfinite(cell_fraction)) {
    return fail("cell_fraction must be positive and finite");
  }
  if (radius_samples < 2) return fail("radius_samples must be at least 2");
  if (max_cells < 64) return fail("max_cells must be at least 64");
  return true;
}

std::size_t DirectionBinner::KeyHash::operator()(const Key& k) const {
  std::uint64_t h = 0x9e3779b97f4a7c15ULL;
  for (std::int64_t v : k) {
    h ^= static_cast<std::uint64_t>(v) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  }
  return static_cast<std::size_t>(h);
}

DirectionBinner::DirectionBinner(const DirectionBinOptions& options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("DirectionBinOptions: " + why);
}

void DirectionBinner::Add(const Eigen::Vector3d& b) {
  if (!b.allFinite()) throw std::invalid_argument("DirectionBinner: non-finite reading");
  ++count_;
  if (h_ > 0.0) {
    Bin(b);
    return;
  }
  buffer_.push_back(b);
  if (buffer_.size() >= options_.radius_samples) Start();
}

// h = cell_fraction * R from the buffered readings; identical readings
// (R = 0) get cells of the readings' own scale, or of 1 at the origin.
void DirectionBinner::Start() {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& b : buffer_) mean += b;
  mean /= static_cast<double>(buffer_.size());
  double ss = 0.0;
  for (const Eigen::Vector3d& b : buffer_) ss += (b - mean).squaredNorm();
  double radius = std::sqrt(ss / static_cast<double>(buffer_.size()));
  if (!(radius > 0.0)) radius = mean.norm() > 0.0 ? mean.norm() : 1.0;
  centre_ = mean;
  h_ = options_.cell_fraction * radius;
  std::vector<Eigen::Vector3d> buffered;
  buffered.swap(buffer_);
  for (const Eigen::Vector3d& b : buffered) Bin(b);
}

void DirectionBinner::Bin(const Eigen::Vector3d& b) {
  Key key;
  for (int j = 0; j < 3; ++j) {
    const double c = std::floor((b(j) - centre_(j)) / h_);
    key[static_cast<std::size_t>(j)] =
        static_cast<std::int64_t>(std::clamp(c, -kMaxCoordinate, kMaxCoordinate));
  }
  DirectionCell& cell = cells_[key];
  // Welford: the mean and the scatter of the cell, one reading at a time.
  ++cell.count;
  const Eigen::Vector3d d = b - cell.mean;
  cell.mean += d / static_cast<double>(cell.count);
  cell.scatter += d * (b - cell.mean).transpose();
  if (cells_.size() > options_.max_cells) Coarsen();
}

// Doubles h and merges each 2 x 2 x 2 block of cells into one.
void DirectionBinner::Coarsen() {
  std::unordered_map<Key, DirectionCell, KeyHash> coarse;
  coarse.reserve(cells_.size() / 4 + 1);
  for (const auto& [key, cell] : cells_) {
    Merge(cell, &coarse[Key{FloorDiv2(key[0]), FloorDiv2(key[1]), FloorDiv2(key[2])}]);
  }
  cells_.swap(coarse);
  h_ *= 2.0;
}

DirectionCells DirectionBinner::Finish() {
  if (h_ == 0.0 && !buffer_.empty()) Start();
  std::vector<std::pair<Key, DirectionCell>> sorted(cells_.begin(), cells_.end());
  std::sort(sorted.begin(), sorted.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  DirectionCells out;
  out.cell_size = h_;
  out.sample_count = count_;
  out.cells.reserve(sorted.size());
  for (auto& [key, cell] : sorted) {
    // The scatter is symmetric; Welford's update leaves rounding asymmetry.
    cell.scatter = 0.5 * (cell.scatter + cell.scatter.transpose()).eval();
    out.cells.push_back(cell);
  }
  cells_.clear();
  buffer_.clear();
  h_ = 0.0;
  count_ = 0;
  return out;
}

}  // namespace magcal
