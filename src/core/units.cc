// The field units of magcal/units.h.
#include "magcal/units.h"

#include <algorithm>
#include <cctype>

namespace magcal {

const char* ToString(FieldUnits units) {
  switch (units) {
    case FieldUnits::kGauss:
      return "gauss";
    case FieldUnits::kMilligauss:
      return "mG";
    case FieldUnits::kMicrotesla:
      return "uT";
    case FieldUnits::kNanotesla:
      return "nT";
    case FieldUnits::kRaw:
      break;
  }
  return "raw";
}

bool FieldUnitsFromString(const std::string& text, FieldUnits* units) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  FieldUnits u;
  if (t == "raw") {
    u = FieldUnits::kRaw;
  } else if (t == "gauss" || t == "g") {
    u = FieldUnits::kGauss;
  } else if (t == "mg" || t == "milligauss") {
    u = FieldUnits::kMilligauss;
  } else if (t == "ut" || t == "microtesla" || t == "\xc2\xb5t" || t == "\xce\xbct") {
    u = FieldUnits::kMicrotesla;
  } else if (t == "nt" || t == "nanotesla") {
    u = FieldUnits::kNanotesla;
  } else {
    return false;
  }
  *units = u;
  return true;
}

double GaussPerUnit(FieldUnits units) {
  switch (units) {
    case FieldUnits::kGauss:
      return 1.0;
    case FieldUnits::kMilligauss:
      return 1e-3;
    case FieldUnits::kMicrotesla:
      return 1e-2;
    case FieldUnits::kNanotesla:
      return 1e-5;
    case FieldUnits::kRaw:
      break;
  }
  return 0.0;
}

}  // namespace magcal
