// A small PNG reader for tests: checks a file is a valid PNG and measures
// how much of it is not background. 8-bit RGB/RGBA/grey, non-interlaced,
// decoded with zlib.
#ifndef MAGCAL_TESTS_PNG_UTIL_H_
#define MAGCAL_TESTS_PNG_UTIL_H_

#include <zlib.h>

#include <cstdint>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

namespace magcal::testing {

struct PngInfo {
  bool valid = false;
  std::string error;
  int width = 0;
  int height = 0;
  // Fraction of pixels whose colour differs from the most common colour.
  double foreground_fraction = 0.0;
};

inline std::uint32_t Be32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) |
         (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]);
}

inline PngInfo InspectPng(const std::string& bytes) {
  PngInfo info;
  const auto* d = reinterpret_cast<const unsigned char*>(bytes.data());
  const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < 33 || !std::equal(sig, sig + 8, d)) {
    info.error = "no PNG signature";
    return info;
  }
  std::size_t pos = 8;
  int depth = 0, colour = 0, interlace = 0;
  std::string idat;
  bool ended = false;
  while (pos + 12 <= bytes.size()) {
    const std::uint32_t len = Be32(d + pos);
    const std::string type(bytes, pos + 4, 4);
    if (pos + 12 + len > bytes.size()) {
      info.error = "truncated chunk " + type;
      return info;
    }
    const unsigned char* body = d + pos + 8;
    if (crc32(crc32(0, d + pos + 4, 4), body, len) != Be32(body + len)) {
      info.error = "bad CRC in chunk " + type;
      return info;
    }
    if (type == "IHDR") {
      info.width = static_cast<int>(Be32(body));
      info.height = static_cast<int>(Be32(body + 4));
      depth = body[8];
      colour = body[9];
      interlace = body[12];
    } else if (type == "IDAT") {
      idat.append(reinterpret_cast<const char*>(body), len);
    } else if (type == "IEND") {
      ended = true;
      break;
    }
    pos += 12 + len;
  }
  if (!ended) {
    info.error = "no IEND chunk";
    return info;
  }
  const int channels = colour == 2 ? 3 : colour == 6 ? 4 : colour == 0 ? 1 : colour == 4 ? 2 : 0;
  if (depth != 8 || channels == 0 || interlace != 0 || info.width <= 0 || info.height <= 0) {
    info.error = "unsupported PNG layout";
    return info;
  }
  const std::size_t stride = static_cast<std::size_t>(info.width) * channels;
  std::vector<unsigned char> raw((stride + 1) * info.height);
  uLongf raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()),
                 idat.size()) != Z_OK ||
      raw_len != raw.size()) {
    info.error = "IDAT does not inflate to the image size";
    return info;
  }
  // Undo the per-row filters (PNG spec section 9).
  std::vector<unsigned char> img(stride * info.height), prev(stride, 0);
  for (int y = 0; y < info.height; ++y) {
    const unsigned char filter = raw[y * (stride + 1)];
    const unsigned char* in = &raw[y * (stride + 1) + 1];
    unsigned char* out = &img[y * stride];
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= static_cast<std::size_t>(channels) ? out[i - channels] : 0;
      const int b = prev[i];
      const int c = i >= static_cast<std::size_t>(channels) ? prev[i - channels] : 0;
      int v = in[i];
      switch (filter) {
        case 0: break;
        case 1: v += a; break;
        case 2: v += b; break;
        case 3: v += (a + b) / 2; break;
        case 4: {
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b),
                    pc = std::abs(p - c);
          v += (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
          break;
        }
        default:
          info.error = "bad row filter";
          return info;
      }
      out[i] = static_cast<unsigned char>(v);
    }
    std::copy(out, out + stride, prev.begin());
  }
  std::map<std::uint32_t, std::size_t> counts;
  const std::size_t pixels = static_cast<std::size_t>(info.width) * info.height;
  for (std::size_t p = 0; p < pixels; ++p) {
    std::uint32_t key = 0;
    for (int ch = 0; ch < std::min(channels, 3); ++ch) key = key << 8 | img[p * channels + ch];
    ++counts[key];
  }
  std::size_t most = 0;
  for (const auto& [k, n] : counts) most = std::max(most, n);
  info.foreground_fraction = 1.0 - static_cast<double>(most) / pixels;
  info.valid = true;
  return info;
}

}  // namespace magcal::testing

#endif  // MAGCAL_TESTS_PNG_UTIL_H_
