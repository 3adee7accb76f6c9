#pragma once
// A robust on-disk container for checkpoint bytes: a fixed header, an opaque payload and a checksum,
// written atomically (temporary file, fsync, rename, fsync of the directory) and verified on reading.
//
// File layout (all integers little-endian, the double as its IEEE-754 bit pattern):
//   offset  size  field
//        0     8  magic "SSDEMCKP"
//        8     4  container format version (kCheckpointFormat; describes this layout, not the payload)
//       12     4  schema_version   (of the payload; the caller's business)
//       16     8  deck_hash
//       24     8  step
//       32     8  time
//       40     8  payload size n
//       48     n  payload
//     48+n     8  FNV-1a-64 of bytes [0, 48+n)
// FNV-1a maps each byte through a bijection of the 64-bit state (xor, then multiplication by an odd prime),
// so any change confined to a single byte always changes the checksum.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace dem {

inline constexpr std::uint32_t kCheckpointFormat = 1;

struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct CheckpointHeader {
  std::uint32_t schema_version = 0;
  std::uint64_t deck_hash = 0;
  std::int64_t step = 0;
  double time = 0.0;
};

struct CheckpointData {
  CheckpointHeader header;
  std::vector<std::uint8_t> payload;
};

// FNV-1a, 64 bit; the default seed is the standard offset basis 0xcbf29ce484222325. `seed` lets a hash be
// continued over several buffers: fnv1a64(b, nb, fnv1a64(a, na)) == hash of a followed by b.
std::uint64_t fnv1a64(const void* data, std::size_t n, std::uint64_t seed = 14695981039346656037ULL);

// Writes header + payload to PATH.tmp.<pid>, fsyncs it, renames it onto PATH and fsyncs the directory.
// A crash at any point leaves either the old PATH or the new one. On failure the temporary file is removed,
// PATH is untouched, and CheckpointError is thrown.
void write_checkpoint(const std::string& path, const CheckpointHeader& h, const std::vector<std::uint8_t>& payload);

// Reads and verifies magic, container format, size, checksum, schema version and deck hash, in that order.
// Any problem throws CheckpointError naming the file and what is wrong.
CheckpointData read_checkpoint(const std::string& path, std::uint32_t expected_schema, std::uint64_t expected_deck_hash);

// DIR/PREFIX-000000123.ckpt (step zero-padded to 9 digits; wider steps simply use more digits).
std::string checkpoint_name(const std::string& dir, const std::string& prefix, std::int64_t step);

// Keeps the `keep` (>= 1) files DIR/PREFIX-<digits>.ckpt with the largest step numbers and deletes the rest.
// Files whose names do not have exactly that form (other prefixes, temporaries, ...) are never touched.
void prune_checkpoints(const std::string& dir, const std::string& prefix, int keep);

// Payload serialisation in native byte order (checkpoints are read back by the same build on the same
// kind of machine; the deck hash and schema version guard the rest). Vectors are a uint64 count + elements.
class ByteWriter {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>, "ByteWriter::put needs a trivially copyable type");
    append(&v, sizeof(T));
  }
  template <class T>
  void put_vector(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>, "ByteWriter::put_vector needs a trivially copyable type");
    put<std::uint64_t>(v.size());
    if (!v.empty()) append(v.data(), v.size() * sizeof(T));
  }
  void put_string(const std::string& s) {
    put<std::uint64_t>(s.size());
    append(s.data(), s.size());
  }
  const std::vector<std::uint8_t>& bytes() const { return buf_; }
  std::vector<std::uint8_t> take() { return std::move(buf_); }

 private:
  void append(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    buf_.insert(buf_.end(), b, b + n);
  }
  std::vector<std::uint8_t> buf_;
};

// Reads what ByteWriter wrote. Does not own the bytes: the buffer must outlive the reader.
class ByteReader {
 public:
  explicit ByteReader(const std::vector<std::uint8_t>& buf) : data_(buf.data()), size_(buf.size()) {}
  explicit ByteReader(std::vector<std::uint8_t>&&) = delete;  // would dangle
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>, "ByteReader::get needs a trivially copyable type");
    T v;
    take(&v, sizeof(T), "value");
    return v;
  }
  template <class T>
  std::vector<T> get_vector() {
    static_assert(std::is_trivially_copyable_v<T>, "ByteReader::get_vector needs a trivially copyable type");
    const std::uint64_t n = get<std::uint64_t>();
    if (n > remaining() / sizeof(T)) overrun(n * sizeof(T), "vector");  // n * sizeof(T) may wrap; message only
    std::vector<T> v(static_cast<std::size_t>(n));
    if (n > 0) take(v.data(), static_cast<std::size_t>(n) * sizeof(T), "vector");
    return v;
  }
  std::string get_string() {
    const std::uint64_t n = get<std::uint64_t>();
    if (n > remaining()) overrun(n, "string");
    std::string s(static_cast<std::size_t>(n), '\0');
    take(s.data(), static_cast<std::size_t>(n), "string");
    return s;
  }
  std::size_t remaining() const { return size_ - pos_; }
  std::size_t position() const { return pos_; }
  bool at_end() const { return pos_ == size_; }
  // Throws CheckpointError if bytes are left over (a payload longer than its reader expects).
  void expect_end() const;

 private:
  void take(void* out, std::size_t n, const char* what) {
    if (n > remaining()) overrun(n, what);
    std::memcpy(out, data_ + pos_, n);
    pos_ += n;
  }
  [[noreturn]] void overrun(std::uint64_t wanted, const char* what) const;
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

}  // namespace dem
