// CSV output: raw samples (SampleCsvWriter, WriteSamplesCsv) and step
// means (WriteStepsCsv).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <vector>

#include "magcal/csv.h"

namespace magcal {

SampleCsvWriter::SampleCsvWriter(std::ostream& out, int digits)
    : out_(out), digits_(std::max(1, std::min(17, digits))) {}

void SampleCsvWriter::WriteHeader(bool labelled) {
  labelled_ = labelled;
  started_ = true;
  out_ << (labelled ? "sweep,angle_deg,bx,by,bz\n" : "bx,by,bz\n");
}

void SampleCsvWriter::Write(const Sample& s) {
  if (!started_) {
    WriteHeader(s.sweep != Sweep::kNone && std::isfinite(s.angle_deg));
  }
  char buf[256];
  if (labelled_) {
    std::snprintf(buf, sizeof buf, "%s,%.17g,%.*g,%.*g,%.*g\n",
                  ToString(s.sweep), s.angle_deg, digits_, s.b(0), digits_,
                  s.b(1), digits_, s.b(2));
  } else {
    std::snprintf(buf, sizeof buf, "%.*g,%.*g,%.*g\n", digits_, s.b(0),
                  digits_, s.b(1), digits_, s.b(2));
  }
  out_ << buf;
}

void SampleCsvWriter::Finish() {
  if (!started_) WriteHeader(false);
}

void WriteSamplesCsv(std::ostream& out, const std::vector<Sample>& samples,
                     int digits) {
  SampleCsvWriter writer(out, digits);
  for (const Sample& s : samples) writer.Write(s);
  writer.Finish();
}

void WriteStepsCsv(std::ostream& out, const std::vector<Step>& steps) {
  out << "sweep,angle_deg,bx,by,bz,sx,sy,sz,count\n";
  char buf[320];
  for (const Step& s : steps) {
    std::snprintf(buf, sizeof buf,
                  "%s,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d\n",
                  ToString(s.sweep), s.angle_deg, s.mean(0), s.mean(1),
                  s.mean(2), s.stddev(0), s.stddev(1), s.stddev(2), s.count);
    out << buf;
  }
}

}  // namespace magcal
