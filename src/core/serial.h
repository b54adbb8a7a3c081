// a small binary format for training state: fixed-width numbers in the machine's byte order
// (little-endian on every target superl builds for), arrays with their element count, and
// tagged sections with their byte size.
//
// Writer appends to a byte string. Reader reads from a byte range it never leaves: every read
// first checks that the bytes are there, every array's count must be the one the caller
// expects (the caller knows its sizes from its own configuration), so a damaged or foreign file
// is a superl::Error naming the file, the section and the field, and never a huge allocation.
//
// floats and doubles are stored as their bit patterns: a state read back is bit-identical.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/rng.h"

namespace superl {

class Writer {
 public:
  void u8(uint8_t v) { raw(&v, 1); }
  void flag(bool v) { u8(v ? 1 : 0); }
  void u32(uint32_t v) { raw(&v, 4); }
  void i32(int32_t v) { raw(&v, 4); }
  void u64(uint64_t v) { raw(&v, 8); }
  void i64(int64_t v) { raw(&v, 8); }
  void f64(double v) { raw(&v, 8); }
  void str(const std::string& s);
  // arrays: a u64 element count, then the elements
  void floats(const float* p, size_t n) { array(p, n, sizeof(float)); }
  void doubles(const double* p, size_t n) { array(p, n, sizeof(double)); }
  void ints(const int32_t* p, size_t n) { array(p, n, sizeof(int32_t)); }
  void bytes(const uint8_t* p, size_t n) { array(p, n, 1); }
  template <class A>
  void floats(const std::vector<float, A>& v) { floats(v.data(), v.size()); }
  void rng(const Rng& r);

  // a section: a 4-character tag, its byte size (u64, filled in by end()), its content
  void begin(const char* tag);
  void end();

  const std::string& data() const { return out_; }
  std::string take() { return std::move(out_); }

 private:
  void raw(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
  void array(const void* p, size_t n, size_t elem);
  std::string out_;
  std::vector<size_t> open_;  // offsets of the size fields of the open sections
};

class Reader {
 public:
  // reads [data, data + n); `label` starts every error message ("checkpoint FILE")
  Reader(const char* data, size_t n, std::string label);
  explicit Reader(const std::string& bytes, std::string label)
      : Reader(bytes.data(), bytes.size(), std::move(label)) {}

  uint8_t u8(const char* what);
  bool flag(const char* what);
  uint32_t u32(const char* what);
  int32_t i32(const char* what);
  uint64_t u64(const char* what);
  int64_t i64(const char* what);
  double f64(const char* what);
  std::string str(const char* what, size_t max_size = 256);
  // arrays of exactly n elements (the count in the file must be n)
  void floats(float* out, size_t n, const char* what) { array(out, n, sizeof(float), what); }
  void doubles(double* out, size_t n, const char* what) { array(out, n, sizeof(double), what); }
  void ints(int32_t* out, size_t n, const char* what) { array(out, n, sizeof(int32_t), what); }
  void bytes(uint8_t* out, size_t n, const char* what) { array(out, n, 1, what); }
  template <class A>
  void floats(std::vector<float, A>& v, const char* what) { floats(v.data(), v.size(), what); }
  void rng(Rng& r, const char* what);

  // the next section, which must carry `tag`: a reader over its content only, named
  // "<label>, section <name>"; this reader moves past it
  Reader section(const char* tag, const char* name);
  // throws unless every byte was read
  void finish() const;

  size_t left() const { return n_ - pos_; }
  const char* cursor() const { return data_ + pos_; }  // the next unread byte
  const std::string& label() const { return label_; }
  [[noreturn]] void fail(const std::string& why) const;

 private:
  void need(size_t n, const char* what) const;
  void array(void* out, size_t n, size_t elem, const char* what);
  const char* data_;
  size_t n_ = 0, pos_ = 0;
  std::string label_;
};

}  // namespace superl
