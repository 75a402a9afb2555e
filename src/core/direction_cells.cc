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
  if (max_cells > (std::size_t{1} << 31))
    return fail("max_cells must be at most 2^31");
  return true;
}

namespace {

// A cell's coordinates mixed: each multiplied by an odd constant, then
// SplitMix64's finaliser, so neighbouring cells spread over the table.
std::uint64_t HashOf(const std::array<std::int64_t, 3>& k) {
  std::uint64_t h = static_cast<std::uint64_t>(k[0]) * 0x9e3779b97f4a7c15ULL +
                    static_cast<std::uint64_t>(k[1]) * 0xc2b2ae3d27d4eb4fULL +
                    static_cast<std::uint64_t>(k[2]) * 0x165667b19e3779f9ULL;
  h ^= h >> 30;
  h *= 0xbf58476d1ce4e5b9ULL;
  h ^= h >> 27;
  h *= 0x94d049bb133111ebULL;
  h ^= h >> 31;
  return h;
}

bool SameKey(const std::array<std::int64_t, 3>& a,
             const std::array<std::int64_t, 3>& b) {
  return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
}

}  // namespace

DirectionCell& DirectionBinner::CellAt(const Key& key) {
  if (2 * (entries_.size() + 1) > slots_.size()) {
    Rehash(std::max<std::size_t>(1024, 2 * slots_.size()));
  }
  const std::uint64_t h = HashOf(key);
  const std::uint32_t tag = static_cast<std::uint32_t>(h >> 32);
  const std::size_t mask = slots_.size() - 1;
  for (std::size_t i = static_cast<std::size_t>(h) & mask;;
       i = (i + 1) & mask) {
    Slot& slot = slots_[i];
    if (slot.index == 0) {
      entries_.push_back(Entry{key, DirectionCell{}});
      slot.tag = tag;
      slot.index = static_cast<std::uint32_t>(entries_.size());
      return entries_.back().cell;
    }
    if (slot.tag == tag) {
      Entry& e = entries_[slot.index - 1];
      if (SameKey(e.key, key)) return e.cell;
    }
  }
}

// `slots` (a power of two) slots for the cells there are.
void DirectionBinner::Rehash(std::size_t slots) {
  slots_.assign(slots, Slot{});
  const std::size_t mask = slots - 1;
  for (std::size_t e = 0; e < entries_.size(); ++e) {
    const std::uint64_t h = HashOf(entries_[e].key);
    std::size_t i = static_cast<std::size_t>(h) & mask;
    while (slots_[i].index != 0) i = (i + 1) & mask;
    slots_[i] = Slot{static_cast<std::uint32_t>(h >> 32),
                     static_cast<std::uint32_t>(e + 1)};
  }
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
  DirectionCell& cell = CellAt(key);
  // Welford: the mean and the scatter of the cell, one reading at a time.
  ++cell.count;
  const Eigen::Vector3d d = b - cell.mean;
  cell.mean += d / static_cast<double>(cell.count);
  cell.scatter += d * (b - cell.mean).transpose();
  if (entries_.size() > options_.max_cells) Coarsen();
}

// Doubles h and merges each 2 x 2 x 2 block of cells into one.
// The fine cells are merged in the order they were made.
void DirectionBinner::Coarsen() {
  std::vector<Entry> fine;
  fine.swap(entries_);
  entries_.reserve(fine.size() / 4 + 1);
  slots_.assign(slots_.size(), Slot{});
  for (const Entry& e : fine) {
    const Key& k = e.key;
    Merge(e.cell,
          &CellAt(Key{FloorDiv2(k[0]), FloorDiv2(k[1]), FloorDiv2(k[2])}));
  }
  h_ *= 2.0;
}

DirectionCells DirectionBinner::Finish() {
  if (h_ == 0.0 && !buffer_.empty()) Start();
  // The cells in the order of their coordinates (an index sort: the
  // entries are large).
  std::vector<std::uint32_t> order(entries_.size());
  for (std::size_t i = 0; i < order.size(); ++i)
    order[i] = static_cast<std::uint32_t>(i);
  std::sort(order.begin(), order.end(),
            [this](std::uint32_t a, std::uint32_t b) {
              return entries_[a].key < entries_[b].key;
            });
  DirectionCells out;
  out.cell_size = h_;
  out.sample_count = count_;
  out.cells.reserve(entries_.size());
  for (std::uint32_t i : order) {
    DirectionCell& cell = entries_[i].cell;
    // The scatter is symmetric; Welford's update leaves rounding asymmetry.
    cell.scatter = 0.5 * (cell.scatter + cell.scatter.transpose()).eval();
    out.cells.push_back(cell);
  }
  entries_.clear();
  slots_.clear();
  buffer_.clear();
  h_ = 0.0;
  count_ = 0;
  return out;
}

}  // namespace magcal
