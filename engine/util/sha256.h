// SHA-256 (FIPS 180-4), for content hashes of stored geometry. Small and dependency-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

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

}  // namespace distinct::detail
