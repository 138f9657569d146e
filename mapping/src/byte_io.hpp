#pragma once
// Little-endian binary records for the mapping's files (checkpoints, the
// patches file): a writer, and a reader that checks every size against the
// bytes that are really there before it allocates.
#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "biscale/core/error.hpp"
#include "biscale/mapping/height_field.hpp"

namespace biscale::mapping::detail {

static_assert(std::endian::native == std::endian::little, "biscale's binary files are little-endian");

class ByteWriter {
 public:
  template <typename T>
  requires std::is_arithmetic_v<T>
  void put(T v) {
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes_.append(p, sizeof v);
  }
  template <typename T>
  void put_span(std::span<const T> v) {
    bytes_.append(reinterpret_cast<const char*>(v.data()), v.size_bytes());
  }
  /// The count, then the values.
  template <typename T>
  void put_vector(const std::vector<T>& v) {
    put<std::uint64_t>(v.size());
    put_span(std::span<const T>(v));
  }
  void put_bytes(const std::string& s) { bytes_ += s; }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

class ByteReader {
 public:
  ByteReader(std::string bytes, std::string where) : bytes_(std::move(bytes)), where_(std::move(where)) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(where_ + ": damaged or from another run: " + what + " (at byte " + std::to_string(at_) + " of " +
                std::to_string(bytes_.size()) + ")");
  }
  template <typename T>
  requires std::is_arithmetic_v<T> T get() {
    T v;
    need(sizeof v, "a value");
    std::memcpy(&v, bytes_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  template <typename T>
  void get_into(std::span<T> out) {
    need(out.size_bytes(), "an array");
    if (out.empty()) return;  // memcpy's pointers must not be null, even for no bytes
    std::memcpy(out.data(), bytes_.data() + at_, out.size_bytes());
    at_ += out.size_bytes();
  }
  /// Exactly `count` values.
  template <typename T>
  std::vector<T> get_vector(std::size_t count) {
    if (get<std::uint64_t>() != count) fail("an array of " + std::to_string(count) + " values");
    std::vector<T> v(count);
    get_into(std::span<T>(v));
    return v;
  }
  /// A counted array of at most `most` values.
  template <typename T>
  std::vector<T> get_sized_vector(std::size_t most) {
    const std::uint64_t count = get<std::uint64_t>();
    if (count > most) fail("an array of " + std::to_string(count) + " values, at most " + std::to_string(most));
    std::vector<T> v(count);
    get_into(std::span<T>(v));
    return v;
  }
  /// `count` cell diagonals, a byte each (Diagonal's values).
  std::vector<Diagonal> get_diagonals(std::size_t count) {
    std::vector<std::uint8_t> b(count);
    get_into(std::span<std::uint8_t>(b));
    std::vector<Diagonal> d;
    d.reserve(count);
    for (std::uint8_t v : b) {
      if (v > std::uint8_t(Diagonal::falling)) fail("a cell diagonal of " + std::to_string(v) + ", not 0 or 1");
      d.push_back(Diagonal(v));
    }
    return d;
  }
  std::string get_bytes(std::size_t count) {
    need(count, "a text");
    std::string s = bytes_.substr(at_, count);
    at_ += count;
    return s;
  }
  std::size_t position() const { return at_; }
  std::size_t remaining() const { return bytes_.size() - at_; }
  const std::string& bytes() const { return bytes_; }
  /// Throws unless every byte was read.
  void finish() const {
    if (at_ != bytes_.size()) fail(std::to_string(bytes_.size() - at_) + " bytes past the end of the content");
  }

 private:
  void need(std::size_t count, const char* what) const {
    if (count > bytes_.size() - at_)
      fail(std::string("truncated: ") + what + " of " + std::to_string(count) + " bytes");
  }
  std::string bytes_;
  std::string where_;
  std::size_t at_ = 0;
};

}  // namespace biscale::mapping::detail
