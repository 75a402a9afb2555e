// Bounded memory for free-rotation data (docs/MATH.md section 3.6): the raw
// readings binned into small cells on the ellipsoid shell, and an evenly
// decimated time series of the samples.
// Cells: cubes of side h = cell_fraction * R in raw-reading space (R the RMS
// distance of the first radius_samples readings from their mean), each
// keeping its count, mean and scatter exactly (Welford); beyond max_cells h
// doubles and the cells merge exactly, so memory is bounded whatever the
// data. The fit (magcal/fit.h, FitOptions::binning) uses the cell means,
// weighted by count, with a second-order correction of the shell's curvature.
// Decimated series: SampleDecimator keeps every k-th sample, at most capacity
// of them, doubling k when full, so the kept samples stay evenly spaced; what
// needs samples in time order (the mixed-recording test, the sphere coverage,
// the report's figures) uses it.
#ifndef MAGCAL_DIRECTION_CELLS_H_
#define MAGCAL_DIRECTION_CELLS_H_

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace magcal {

// Free-rotation datasets with more samples than this are fitted on cells
// by default (FitOptions::binning = kAuto), and a CSV read keeps at most
// this many samples (evenly decimated); with at most this many, every
// sample is kept and fitted, as before binning existed.
inline constexpr std::size_t kMaxKeptSamples = std::size_t{1} << 18;  // 262,144

// Whether free-rotation samples are binned into direction cells (the fit:
// FitOptions::binning; reading: ReadOptions::binning): kAuto above
// kMaxKeptSamples samples, kOn always, kOff never (every sample kept and
// fitted, whatever the memory).
enum class Binning { kAuto, kOn, kOff };
const char* ToString(Binning binning);  // "auto", "on", "off"
bool BinningFromString(const std::string& text, Binning* binning);

struct DirectionCell {
  long long count = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  // Sum over the cell's samples of (b - mean)(b - mean)^T.
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
};

struct DirectionCells {
  std::vector<DirectionCell> cells;  // ordered by cell coordinates
  double cell_size = 0.0;            // h, raw units
  std::size_t sample_count = 0;      // samples binned (sum of the counts)
  bool empty() const { return cells.empty(); }
};

struct DirectionBinOptions {
  // h / R (see the top of this header); the accuracy behind the default:
  // docs/MATH.md section 3.6 and bench/README.md.
  double cell_fraction = 1.0 / 64.0;
  std::size_t radius_samples = 4096;  // the samples R and c come from
  std::size_t max_cells = std::size_t{1} << 17;  // 64 to 2^31
  // False with a reason for options that cannot work.
  bool IsValid(std::string* error) const;
};

// Bins readings one at a time; memory is bounded by max_cells plus the
// first radius_samples readings.
class DirectionBinner {
 public:
  // Throws std::invalid_argument for invalid options.
  explicit DirectionBinner(const DirectionBinOptions& options = {});
  // Throws std::invalid_argument for a non-finite reading.
  void Add(const Eigen::Vector3d& b);
  std::size_t count() const { return count_; }
  // All cells; the binner is emptied.
  DirectionCells Finish();

 private:
  using Key = std::array<std::int64_t, 3>;
  struct Entry {
    Key key;
    DirectionCell cell;
  };
  void Start();  // h and c from the buffer, then bins it
  void Bin(const Eigen::Vector3d& b);
  void Coarsen();
  // The cell of `key`, added empty where there is none. The cells are kept
  // in a flat open-addressing table (linear probing, at most half full):
  // entries_ in the order the cells were made, slots_ their indices by
  // hash, each with the hash's high bits, so that a probe reads an entry
  // only where they match.
  DirectionCell& CellAt(const Key& key);
  void Rehash(std::size_t slots);
  struct Slot {
    std::uint32_t tag = 0;    // the hash's high 32 bits
    std::uint32_t index = 0;  // into entries_, plus 1; 0: empty
  };
  DirectionBinOptions options_;
  std::vector<Eigen::Vector3d> buffer_;
  std::vector<Entry> entries_;
  std::vector<Slot> slots_;
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();
  double h_ = 0.0;
  std::size_t count_ = 0;
};

// The samples' readings binned (a Dataset's samples, for example).
template <typename SampleRange>
DirectionCells BinReadings(const SampleRange& samples, const DirectionBinOptions& options = {}) {
  DirectionBinner binner(options);
  for (const auto& s : samples) binner.Add(s.b);
  return binner.Finish();
}

// Keeps an evenly decimated series of at most `capacity` items.
template <typename T>
class Decimator {
 public:
  explicit Decimator(std::size_t capacity = kMaxKeptSamples)
      : capacity_(capacity < 2 ? 2 : capacity) {}
  void Add(const T& item) {
    if (seen_++ % stride_ != 0) return;
    if (kept_.size() == capacity_) {
      // Keep indices 0, 2k, 4k, ...: every other kept item.
      std::size_t j = 0;
      for (std::size_t i = 0; i < kept_.size(); i += 2) kept_[j++] = kept_[i];
      kept_.resize(j);
      stride_ *= 2;
      if ((seen_ - 1) % stride_ != 0) return;
    }
    kept_.push_back(item);
  }
  std::size_t stride() const { return stride_; }  // k
  std::size_t seen() const { return seen_; }
  const std::vector<T>& kept() const { return kept_; }
  std::vector<T> Take() { return std::move(kept_); }

 private:
  std::size_t capacity_;
  std::size_t stride_ = 1;
  std::size_t seen_ = 0;
  std::vector<T> kept_;
};

}  // namespace magcal

#endif  // MAGCAL_DIRECTION_CELLS_H_
