#include "core/checkpoint_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <system_error>
#include <utility>

namespace dem {

namespace {

constexpr char kMagic[8] = {'S', 'S', 'D', 'E', 'M', 'C', 'K', 'P'};
constexpr std::size_t kHeaderBytes = 48;    // magic .. payload size
constexpr std::size_t kChecksumBytes = 8;

std::string errno_text(int e) { return std::error_code(e, std::generic_category()).message(); }

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw CheckpointError("checkpoint " + path + ": " + what);
}

void store_le(std::uint8_t* p, std::uint64_t v, int nbytes) {
  for (int i = 0; i < nbytes; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint64_t load_le(const std::uint8_t* p, int nbytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < nbytes; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

// write(2) until done, retrying on EINTR and short writes. Returns 0 or an errno value.
int write_all(int fd, const std::uint8_t* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return 0;
}

std::string parent_dir(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

}  // namespace

std::uint64_t fnv1a64(const void* data, std::size_t n, std::uint64_t seed) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint64_t h = seed;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ULL;
  }
  return h;
}

void write_checkpoint(const std::string& path, const CheckpointHeader& h, const std::vector<std::uint8_t>& payload) {
  std::uint8_t head[kHeaderBytes];
  std::memcpy(head, kMagic, 8);
  store_le(head + 8, kCheckpointFormat, 4);
  store_le(head + 12, h.schema_version, 4);
  store_le(head + 16, h.deck_hash, 8);
  store_le(head + 24, static_cast<std::uint64_t>(h.step), 8);
  store_le(head + 32, std::bit_cast<std::uint64_t>(h.time), 8);
  store_le(head + 40, payload.size(), 8);
  std::uint8_t tail[kChecksumBytes];
  store_le(tail, fnv1a64(payload.data(), payload.size(), fnv1a64(head, kHeaderBytes)), 8);

  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail(path, "cannot create temporary file " + tmp + ": " + errno_text(errno));
  // From here on, any failure removes the temporary and leaves PATH as it was.
  auto abandon = [&](const std::string& what, int e) {
    ::unlink(tmp.c_str());
    fail(path, what + ": " + errno_text(e));
  };
  int e = write_all(fd, head, kHeaderBytes);
  if (e == 0 && !payload.empty()) e = write_all(fd, payload.data(), payload.size());
  if (e == 0) e = write_all(fd, tail, kChecksumBytes);
  if (e != 0) {
    ::close(fd);
    abandon("cannot write " + tmp, e);
  }
  if (::fsync(fd) != 0) {
    e = errno;
    ::close(fd);
    abandon("cannot fsync " + tmp, e);
  }
  if (::close(fd) != 0) abandon("cannot close " + tmp, errno);
  if (::rename(tmp.c_str(), path.c_str()) != 0) abandon("cannot rename " + tmp + " onto it", errno);

  // Make the rename itself durable. The new file is already complete and in place, so a failure here
  // is reported but nothing is undone.
  const std::string dir = parent_dir(path);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) fail(path, "written, but cannot open directory " + dir + " to fsync it: " + errno_text(errno));
  if (::fsync(dfd) != 0 && errno != EINVAL) {  // EINVAL: the file system cannot fsync directories
    e = errno;
    ::close(dfd);
    fail(path, "written, but cannot fsync directory " + dir + ": " + errno_text(e));
  }
  ::close(dfd);
}

CheckpointData read_checkpoint(const std::string& path, std::uint32_t expected_schema, std::uint64_t expected_deck_hash) {
  std::vector<std::uint8_t> buf;
  {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) fail(path, "cannot open: " + errno_text(errno));
    std::uint8_t chunk[65536];
    std::size_t got;
    while ((got = std::fread(chunk, 1, sizeof chunk, f)) > 0) buf.insert(buf.end(), chunk, chunk + got);
    const bool bad = std::ferror(f) != 0;
    const int e = errno;
    std::fclose(f);
    if (bad) fail(path, "cannot read: " + errno_text(e));
  }
  const std::size_t n = buf.size();

  // Magic: a short file whose bytes are a prefix of the magic is a truncated checkpoint, anything else is not one.
  const std::size_t nmagic = std::min<std::size_t>(n, 8);
  if (n == 0 || std::memcmp(buf.data(), kMagic, nmagic) != 0) fail(path, "not a subsoil-dem checkpoint (bad magic bytes)");
  const std::size_t min_size = kHeaderBytes + kChecksumBytes;
  if (n < min_size)
    fail(path, "truncated: " + std::to_string(n) + " of at least " + std::to_string(min_size) + " bytes");

  const auto format = static_cast<std::uint32_t>(load_le(buf.data() + 8, 4));
  if (format != kCheckpointFormat)
    fail(path, "container format version " + std::to_string(format) + ", this build reads " +
                   std::to_string(kCheckpointFormat));

  const std::uint64_t payload_size = load_le(buf.data() + 40, 8);
  if (payload_size > std::numeric_limits<std::uint64_t>::max() - min_size)
    fail(path, "corrupt header: payload size " + std::to_string(payload_size));
  const std::uint64_t expected_size = min_size + payload_size;
  if (n < expected_size)
    fail(path, "truncated: " + std::to_string(n) + " of " + std::to_string(expected_size) + " bytes");
  if (n > expected_size)
    fail(path, "size mismatch: " + std::to_string(n) + " bytes, header says " + std::to_string(expected_size) +
                   " (trailing data)");

  const std::size_t body = kHeaderBytes + static_cast<std::size_t>(payload_size);
  const std::uint64_t stored = load_le(buf.data() + body, 8);
  const std::uint64_t computed = fnv1a64(buf.data(), body);
  if (stored != computed) fail(path, "checksum mismatch (file is corrupt)");

  CheckpointData d;
  d.header.schema_version = static_cast<std::uint32_t>(load_le(buf.data() + 12, 4));
  d.header.deck_hash = load_le(buf.data() + 16, 8);
  d.header.step = static_cast<std::int64_t>(load_le(buf.data() + 24, 8));
  d.header.time = std::bit_cast<double>(load_le(buf.data() + 32, 8));
  if (d.header.schema_version != expected_schema)
    fail(path, "schema version " + std::to_string(d.header.schema_version) + ", this build reads " +
                   std::to_string(expected_schema));
  if (d.header.deck_hash != expected_deck_hash) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "written by another deck (deck hash %016llx, expected %016llx)",
                  static_cast<unsigned long long>(d.header.deck_hash),
                  static_cast<unsigned long long>(expected_deck_hash));
    fail(path, msg);
  }
  d.payload.assign(buf.begin() + kHeaderBytes, buf.begin() + static_cast<std::ptrdiff_t>(body));
  return d;
}

std::string checkpoint_name(const std::string& dir, const std::string& prefix, std::int64_t step) {
  char num[32];
  std::snprintf(num, sizeof num, "%09lld", static_cast<long long>(step));
  const std::string file = prefix + "-" + num + ".ckpt";
  return dir.empty() ? file : (std::filesystem::path(dir) / file).string();
}

void prune_checkpoints(const std::string& dir, const std::string& prefix, int keep) {
  if (keep < 1) throw std::invalid_argument("prune_checkpoints: keep must be >= 1, got " + std::to_string(keep));
  namespace fs = std::filesystem;
  const std::string head = prefix + "-";
  const std::string ext = ".ckpt";
  std::vector<std::pair<std::int64_t, fs::path>> found;
  std::error_code ec;
  const fs::path root = dir.empty() ? fs::path(".") : fs::path(dir);
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= head.size() + ext.size()) continue;
    if (name.compare(0, head.size(), head) != 0) continue;
    if (name.compare(name.size() - ext.size(), ext.size(), ext) != 0) continue;
    const std::string digits = name.substr(head.size(), name.size() - head.size() - ext.size());
    if (digits.size() > 18 || !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    std::error_code ec2;
    if (!it->is_regular_file(ec2)) continue;
    found.emplace_back(std::stoll(digits), it->path());
  }
  if (ec) throw CheckpointError("prune_checkpoints: cannot list " + root.string() + ": " + ec.message());
  // Newest first; equal steps (e.g. "-7" and "-007") ordered by name so the choice is deterministic.
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second > b.second;
  });
  for (std::size_t i = static_cast<std::size_t>(keep); i < found.size(); ++i) {
    std::error_code ec3;
    fs::remove(found[i].second, ec3);
    if (ec3) throw CheckpointError("prune_checkpoints: cannot delete " + found[i].second.string() + ": " + ec3.message());
  }
}

void ByteReader::expect_end() const {
  if (!at_end())
    throw CheckpointError("checkpoint payload: " + std::to_string(remaining()) + " unread bytes left over at offset " +
                          std::to_string(pos_));
}

void ByteReader::overrun(std::uint64_t wanted, const char* what) const {
  throw CheckpointError("checkpoint payload overrun: reading a " + std::string(what) + " of " + std::to_string(wanted) +
                        " bytes at offset " + std::to_string(pos_) + ", only " + std::to_string(remaining()) + " left");
}

}  // namespace dem
