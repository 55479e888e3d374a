// JPEG-shaped payloads for the ingest tests: the SOI and EOI markers around bytes that are not
// meant to be decoded.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace ingest_test {

// Puts SOI (FF D8) first and EOI (FF D9) last in `b` (at least 4 bytes).
inline void mark_as_jpeg(std::vector<uint8_t>& b) {
  b[0] = 0xFF;
  b[1] = 0xD8;
  b[b.size() - 2] = 0xFF;
  b[b.size() - 1] = 0xD9;
}

// `size` bytes of `fill` between the markers.
inline std::vector<uint8_t> fake_jpeg(size_t size, uint8_t fill) {
  std::vector<uint8_t> jpeg(size, fill);
  mark_as_jpeg(jpeg);
  return jpeg;
}

}  // namespace ingest_test
