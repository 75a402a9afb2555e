// CSV input and output of turntable and free-rotation data.
//
// Fields are separated by commas, semicolons, tabs or runs of spaces: the
// delimiter is detected from the header line (ReadOptions::delimiter).
// A header names the columns, in any order:
//   sweep,angle_deg,bx,by,bz   turntable data (sweep is x, y or z)
//   bx,by,bz                   free-rotation data
//   sweep,bx,by,bz             free rotation with sweep labels (hand turns
//                              about one axis, no angles)
// A field column may carry its units as a suffix: bx_gauss, bx_mg, bx_ut,
// bx_nt (any case; Dataset::units). A file without a header is read with
// ReadOptions::no_header or field_positions: free rotation, the field in
// columns 1,2,3 or those given.
// An optional t_s column fills Sample::t_s (its times must increase from
// row to row); other columns (temp_c, ...) are ignored. Lines starting with '#' and
// blank lines are skipped; CRLF line ends, a UTF-8 byte-order mark and spaces
// around fields are accepted. Values are parsed with std::from_chars.
#ifndef MAGCAL_CSV_H_
#define MAGCAL_CSV_H_

#include <array>
#include <cstddef>
#include <functional>
#include <istream>
#include <ostream>
#include <string>

#include "magcal/sweep_data.h"

namespace magcal {

// The longest line ReadCsv accepts, in bytes (1 MiB).
inline constexpr std::size_t kMaxCsvLineBytes = std::size_t{1} << 20;

struct ReadOptions {
  // Names of the three field columns (to read files such as mx,my,mz). A
  // header column matches a name exactly or with a units suffix
  // (name_gauss, name_mg, name_ut, name_nt), which sets Dataset::units.
  std::array<std::string, 3> field_columns = {"bx", "by", "bz"};
  // The field delimiter: 0 detects it from the header line (the most
  // frequent of ',', ';' and '\t'; runs of spaces where the line has none of
  // them), or ',', ';', '\t', or ' ' (runs of spaces and tabs).
  char delimiter = 0;
  // No header: every content line is data, free rotation, the field in the
  // columns of field_positions (1-based; 1,2,3 where all are 0). Set
  // field_positions alone to read a header-less file too.
  bool no_header = false;
  std::array<int, 3> field_positions = {0, 0, 0};
  // The readings' units where the file does not say (kRaw: only a column
  // suffix sets them); an error where a suffix says otherwise.
  FieldUnits units = FieldUnits::kRaw;
  std::string sweep_column = "sweep";
  std::string angle_column = "angle_deg";
  // Optional time stamps, s, into Sample::t_s when the column exists
  // (empty: never read); they must increase from row to row.
  std::string time_column = "t_s";
  // Lines to skip before the header (a preamble such as "Fs,50.00").
  std::size_t skip_lines = 0;
  // Data rows to skip after the header (e.g. the sensor at rest first).
  std::size_t skip_rows = 0;
  // Keep the raw samples of turntable data (Dataset::samples) besides the
  // step means. Memory then grows with the number of samples.
  bool keep_samples = false;
  // Free rotation: binning into direction cells while reading
  // (magcal/direction_cells.h). kAuto: a file of more than kMaxKeptSamples
  // rows is binned and keeps an evenly decimated series of at most
  // kMaxKeptSamples samples (Dataset::samples, sample_stride), so memory is
  // bounded; a smaller file keeps every sample and no cells. kOn: binned
  // whatever the size (and decimated beyond kMaxKeptSamples). kOff: every
  // sample, no cells.
  Binning binning = Binning::kAuto;
  DirectionBinOptions bin_options;
  // Turntable sweeps need at least this many distinct angles.
  int min_angles_per_sweep = 3;
  // Called every 65,536 data rows with the rows read so far, for a progress
  // display; empty: never.
  std::function<void(std::size_t)> progress;
};

// Hostile input (issue 8). A last line without a line end is read; columns
// may come in any order; a column named twice is an error. Values are parsed
// with std::from_chars (no locale): every finite double is accepted,
// subnormal ones (4.9e-324 to 2.2e-308 in magnitude) included, as the
// nearest double; values that round to infinity (beyond 1.8e308) or to zero
// (below 4.9e-324) are errors ("too large", "too small"), and so are inf and
// nan. Averaging turntable samples near 1.8e308 overflows: an error naming
// the step's line. A NUL byte (binary data), a UTF-16 byte-order mark and a
// line longer than kMaxCsvLineBytes are errors; memory stays bounded by that
// line length plus the steps (turntable) or the samples (free rotation).
//
// Each error that an option fixes names it: a missing column suggests
// the --columns that match the header (mx,my,mz; MagX,MagY,MagZ), a header
// of numbers suggests --no-header, and a preamble before the header
// suggests the --skip-lines that reach it.
//
// Reads a file. Throws InputError (file, line, column, what was expected) for
// a file that cannot be read (with the system's reason: "No such file or
// directory", "Is a directory", "Permission denied", ...), a missing header
// or column, a non-numeric or non-finite value, an unknown sweep label, a row
// with too few fields, a time stamp that does not increase (repeated or
// going back), no data rows, or a sweep with fewer than
// min_angles_per_sweep distinct angles.
Dataset ReadCsv(const std::string& path, const ReadOptions& options = {});
// The same from a stream; `name` is used in messages.
Dataset ReadCsv(std::istream& in, const std::string& name,
                const ReadOptions& options = {});

// The rows of a file one at a time, in file order, none kept: `sink` gets
// each row's sample (with its sweep label and angle where the file has
// them) and 1-based line. The row checks of ReadCsv apply (fields, numbers,
// time stamps); the turntable checks of whole sweeps do not. Returns the
// dataset without samples or steps (its source, kind and units). Throws
// InputError as ReadCsv, and what `sink` throws.
using RowSink = std::function<void(const Sample&, std::size_t)>;
Dataset ForEachCsvRow(const std::string& path, const ReadOptions& options,
                      const RowSink& sink);

// Writes raw samples: "sweep,angle_deg,bx,by,bz" for samples with sweep
// labels and angles, "bx,by,bz" otherwise, with `digits` significant digits
// (17 round-trips a double exactly). The first sample decides the columns.
void WriteSamplesCsv(std::ostream& out, const std::vector<Sample>& samples,
                     int digits = 17);

// The rows of WriteSamplesCsv one sample at a time, for samples that are
// never all in memory: the header goes out with the first sample (whose
// sweep label and angle decide the columns, as in WriteSamplesCsv) or, when
// there is none, from Finish(). Writing Write(s) for every sample and then
// Finish() gives the bytes of WriteSamplesCsv. `out` must outlive the writer.
class SampleCsvWriter {
 public:
  explicit SampleCsvWriter(std::ostream& out, int digits = 17);
  void Write(const Sample& sample);
  // Writes the header if no sample was written.
  void Finish();

 private:
  void WriteHeader(bool labelled);
  std::ostream& out_;
  int digits_;
  bool started_ = false;
  bool labelled_ = false;
};
// Writes step means: sweep,angle_deg,bx,by,bz,sx,sy,sz,count.
void WriteStepsCsv(std::ostream& out, const std::vector<Step>& steps);

}  // namespace magcal

#endif  // MAGCAL_CSV_H_
