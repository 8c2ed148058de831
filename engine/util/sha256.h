// SHA-256 (FIPS 180-4), for content hashes of stored geometry. Small and dependency-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace distinct::detail {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t size);
  // Lower-case hex digest; the object must not be updated afterwards.
  std::string hex();

 private:
  void block(const std::uint8_t* p);
  std::uint32_t h_[8];
  std::uint8_t buf_[64];
  std::size_t used_ = 0;
  std::uint64_t bytes_ = 0;
};

// The digest of one buffer: the one wrapper every caller with a single buffer uses.
inline std::string sha256_hex(const void* data, std::size_t size) {
  Sha256 h;
  h.update(data, size);
  return h.hex();
}
inline std::string sha256_hex(std::string_view text) { return sha256_hex(text.data(), text.size()); }

// The value of one digit of hex() (0-9, a-f); -1 for any other character.
inline int hex_digit(char c) { return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1; }

// Whether h reads as a digest of hex(): 64 digits.
inline bool is_sha256_hex(const std::string& h) {
  if (h.size() != 64) return false;
  for (char c : h)
    if (hex_digit(c) < 0) return false;
  return true;
}

}  // namespace distinct::detail
