// Checkpoint container: round trip, every kind of damaged or foreign file refused with a clear message,
// atomic replacement, pruning, and the payload byte writer/reader.
#include <catch2/catch.hpp>

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/checkpoint_file.hpp"

namespace fs = std::filesystem;
using dem::CheckpointError;
using dem::CheckpointHeader;

namespace {

constexpr std::uint64_t kDeck = 0x0123456789abcdefULL;
constexpr std::uint32_t kSchema = 1;

// A fresh, empty directory per test case, removed afterwards.
struct TempDir {
  fs::path path;
  TempDir() {
    static int counter = 0;
    path = fs::temp_directory_path() /
           ("dem_ckpt_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

std::vector<std::uint8_t> read_bytes(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const std::string& p, const std::vector<std::uint8_t>& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

std::vector<std::uint8_t> sample_payload(std::size_t n, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> p(n);
  for (auto& b : p) b = static_cast<std::uint8_t>(rng());
  return p;
}

CheckpointHeader sample_header() { return {kSchema, kDeck, 123456, 0.1 + 0.2}; }

// The message of the CheckpointError that reading `path` throws ("" if it does not throw).
std::string read_error(const std::string& path, std::uint32_t schema = kSchema, std::uint64_t deck = kDeck) {
  try {
    dem::read_checkpoint(path, schema, deck);
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "";
}

bool has_temporaries(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) return true;
  return false;
}

}  // namespace

TEST_CASE("fnv1a64 matches the published test vectors", "[checkpoint]") {
  CHECK(dem::fnv1a64("", 0) == 0xcbf29ce484222325ULL);
  CHECK(dem::fnv1a64("a", 1) == 0xaf63dc4c8601ec8cULL);
  CHECK(dem::fnv1a64("foobar", 6) == 0x85944171f73967e8ULL);
  // Chaining through the seed equals hashing the concatenation.
  CHECK(dem::fnv1a64("bar", 3, dem::fnv1a64("foo", 3)) == dem::fnv1a64("foobar", 6));
}

TEST_CASE("checkpoint round trip", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("a.ckpt");
  for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{100000}}) {
    const auto payload = sample_payload(n);
    dem::write_checkpoint(p, sample_header(), payload);
    const dem::CheckpointData got = dem::read_checkpoint(p, kSchema, kDeck);
    CHECK(got.header.schema_version == kSchema);
    CHECK(got.header.deck_hash == kDeck);
    CHECK(got.header.step == 123456);
    CHECK(got.header.time == 0.1 + 0.2);  // bit-exact
    CHECK(got.payload == payload);
    CHECK(fs::file_size(p) == 56 + n);
  }
  // Negative steps and special times survive too.
  dem::write_checkpoint(p, {kSchema, kDeck, -5, -0.0}, {});
  const auto got = dem::read_checkpoint(p, kSchema, kDeck);
  CHECK(got.header.step == -5);
  CHECK(std::signbit(got.header.time));
}

TEST_CASE("truncated checkpoints are refused", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("t.ckpt");
  dem::write_checkpoint(p, sample_header(), sample_payload(1000));
  const auto full = read_bytes(p);
  REQUIRE(full.size() == 1056);
  for (std::size_t keep : {std::size_t{1055}, std::size_t{600}, std::size_t{56}, std::size_t{48}, std::size_t{30},
                           std::size_t{8}, std::size_t{3}}) {
    write_bytes(p, std::vector<std::uint8_t>(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(keep)));
    const std::string msg = read_error(p);
    INFO(msg);
    CHECK(msg.find(p) != std::string::npos);
    CHECK(msg.find("truncated: " + std::to_string(keep) + " of") != std::string::npos);
  }
  write_bytes(p, std::vector<std::uint8_t>(full.begin(), full.end() - 1));
  CHECK(read_error(p).find("truncated: 1055 of 1056 bytes") != std::string::npos);
  // Bytes appended after a good checkpoint are refused too.
  auto longer = full;
  longer.push_back(0);
  write_bytes(p, longer);
  CHECK(read_error(p).find("trailing data") != std::string::npos);
}

TEST_CASE("one flipped byte anywhere is refused", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("f.ckpt");
  dem::write_checkpoint(p, sample_header(), sample_payload(200));
  const auto good = read_bytes(p);
  // Every byte after the magic and format fields (which have their own messages) and outside the size
  // field (which shows as a truncation or trailing data): the checksum must catch it.
  for (std::size_t i = 12; i < good.size(); ++i) {
    if (i >= 40 && i < 48) continue;
    for (std::uint8_t mask : {std::uint8_t{0x01}, std::uint8_t{0x80}, std::uint8_t{0xff}}) {
      auto bad = good;
      bad[i] ^= mask;
      write_bytes(p, bad);
      const std::string msg = read_error(p);
      INFO("byte " << i << " mask " << int(mask) << ": " << msg);
      REQUIRE(msg.find("checksum mismatch") != std::string::npos);
    }
  }
  // Any damage at all is refused (magic, format and size bytes included).
  for (std::size_t i = 0; i < 48; ++i) {
    auto bad = good;
    bad[i] ^= 0x10;
    write_bytes(p, bad);
    INFO("byte " << i);
    CHECK_FALSE(read_error(p).empty());
  }
}

TEST_CASE("a checkpoint of another deck is refused", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("deck.ckpt");
  dem::write_checkpoint(p, sample_header(), sample_payload(10));
  const std::string msg = read_error(p, kSchema, kDeck + 1);
  INFO(msg);
  CHECK(msg.find("written by another deck") != std::string::npos);
  CHECK(msg.find(p) != std::string::npos);
}

TEST_CASE("a checkpoint of another schema version is refused", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("schema.ckpt");
  dem::write_checkpoint(p, {3, kDeck, 1, 0.0}, sample_payload(10));
  const std::string msg = read_error(p, 1, kDeck);
  INFO(msg);
  CHECK(msg.find("schema version 3, this build reads 1") != std::string::npos);
}

TEST_CASE("files that are not checkpoints are refused", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("text.ckpt");
  std::ofstream(p) << "Lorem ipsum dolor sit amet, consectetur adipiscing elit, sed do eiusmod tempor incididunt\n";
  CHECK(read_error(p).find("not a subsoil-dem checkpoint") != std::string::npos);
  write_bytes(p, {});
  CHECK(read_error(p).find("not a subsoil-dem checkpoint") != std::string::npos);
  write_bytes(p, sample_payload(5000, 99));
  CHECK(read_error(p).find("not a subsoil-dem checkpoint") != std::string::npos);
  // Right magic, unknown container format.
  dem::write_checkpoint(p, sample_header(), {});
  auto b = read_bytes(p);
  b[8] = 9;
  write_bytes(p, b);
  CHECK(read_error(p).find("container format version 9, this build reads 1") != std::string::npos);
}

TEST_CASE("a missing checkpoint is refused", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("nothing-here.ckpt");
  const std::string msg = read_error(p);
  INFO(msg);
  CHECK(msg.find("cannot open") != std::string::npos);
  CHECK(msg.find(p) != std::string::npos);
  CHECK(read_error(d.path.string()) != "");  // a directory is not a checkpoint either
}

TEST_CASE("writing is atomic", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("atomic.ckpt");
  const auto old_payload = sample_payload(300, 1);
  dem::write_checkpoint(p, sample_header(), old_payload);
  CHECK_FALSE(has_temporaries(d.path));

  SECTION("replacing succeeds and leaves no temporary") {
    const auto new_payload = sample_payload(500, 2);
    dem::write_checkpoint(p, {kSchema, kDeck, 7, 1.5}, new_payload);
    CHECK_FALSE(has_temporaries(d.path));
    const auto got = dem::read_checkpoint(p, kSchema, kDeck);
    CHECK(got.header.step == 7);
    CHECK(got.payload == new_payload);
  }

  SECTION("a write that fails midway leaves the old checkpoint and no temporary") {
    // Limit the size of files this process may write, so that write(2) fails with EFBIG partway through the
    // temporary file (SIGXFSZ ignored so that the failure is an error return, not death).
    rlimit old_limit{};
    REQUIRE(::getrlimit(RLIMIT_FSIZE, &old_limit) == 0);
    auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
    rlimit small = old_limit;
    small.rlim_cur = 4096;
    REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
    std::string msg;
    try {
      dem::write_checkpoint(p, {kSchema, kDeck, 8, 2.0}, sample_payload(100000, 3));
    } catch (const CheckpointError& e) {
      msg = e.what();
    }
    ::setrlimit(RLIMIT_FSIZE, &old_limit);
    std::signal(SIGXFSZ, old_handler);
    INFO(msg);
    CHECK(msg.find("cannot write") != std::string::npos);
    CHECK_FALSE(has_temporaries(d.path));
    const auto got = dem::read_checkpoint(p, kSchema, kDeck);
    CHECK(got.header.step == 123456);
    CHECK(got.payload == old_payload);
  }

  SECTION("a temporary that cannot be created leaves the old checkpoint") {
    // Occupy the temporary's name with a directory: open(2) fails before anything is written.
    const fs::path tmp = p + ".tmp." + std::to_string(::getpid());
    fs::create_directory(tmp);
    CHECK_THROWS_AS(dem::write_checkpoint(p, {kSchema, kDeck, 9, 3.0}, sample_payload(10)), CheckpointError);
    fs::remove(tmp);
    CHECK(dem::read_checkpoint(p, kSchema, kDeck).payload == old_payload);
  }

  SECTION("a failed rename removes the temporary") {
    // The target is a non-empty directory, so rename(2) fails after the temporary is complete.
    const std::string q = d.file("occupied");
    fs::create_directories(fs::path(q) / "x");
    CHECK_THROWS_WITH(dem::write_checkpoint(q, sample_header(), sample_payload(10)),
                      Catch::Contains("cannot rename"));
    CHECK_FALSE(has_temporaries(d.path));
    CHECK(dem::read_checkpoint(p, kSchema, kDeck).payload == old_payload);
  }

  SECTION("a missing directory fails cleanly") {
    CHECK_THROWS_AS(dem::write_checkpoint(d.file("no/such/dir/x.ckpt"), sample_header(), {}), CheckpointError);
  }
}

TEST_CASE("checkpoint names", "[checkpoint]") {
  CHECK(dem::checkpoint_name("out", "run", 123) == "out/run-000000123.ckpt");
  CHECK(dem::checkpoint_name("out/", "run", 0) == "out/run-000000000.ckpt");
  CHECK(dem::checkpoint_name("", "run", 1234567890123) == "run-1234567890123.ckpt");
}

TEST_CASE("prune keeps the newest K checkpoints", "[checkpoint]") {
  TempDir d;
  const std::string dir = d.path.string();
  // Written out of order, with a gap in width (step 1000000000 has 10 digits) to show the order is numeric.
  const std::vector<std::int64_t> steps = {50, 10, 1000000000, 30, 20, 40, 999999999};
  for (std::int64_t s : steps) dem::write_checkpoint(dem::checkpoint_name(dir, "run", s), {kSchema, kDeck, s, 0.0}, {});
  // Bystanders that must survive: another prefix, a prefix that extends "run", a temporary, another extension.
  for (const char* name : {"other-000000001.ckpt", "run2-000000001.ckpt", "run-000000001.ckpt.tmp.42", "run-000000001.txt",
                           "run-abc.ckpt", "notes.txt"})
    std::ofstream(d.file(name)) << "x";

  dem::prune_checkpoints(dir, "run", 3);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(d.path)) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  const std::vector<std::string> expected = {"notes.txt",           "other-000000001.ckpt", "run-000000001.ckpt.tmp.42",
                                             "run-000000001.txt",   "run-000000050.ckpt",   "run-1000000000.ckpt",
                                             "run-999999999.ckpt",  "run-abc.ckpt",         "run2-000000001.ckpt"};
  CHECK(left == expected);

  // Keeping more than exist deletes nothing; keep < 1 is refused.
  dem::prune_checkpoints(dir, "run", 10);
  CHECK(fs::exists(d.file("run-000000050.ckpt")));
  CHECK_THROWS_AS(dem::prune_checkpoints(dir, "run", 0), std::invalid_argument);
  dem::prune_checkpoints(dir, "run", 1);
  CHECK(fs::exists(d.file("run-1000000000.ckpt")));
  CHECK_FALSE(fs::exists(d.file("run-999999999.ckpt")));
}

TEST_CASE("ByteWriter and ByteReader round trip and refuse overruns", "[checkpoint]") {
  struct Pod {
    int a;
    double b;
  };
  dem::ByteWriter w;
  w.put<std::int32_t>(-7);
  w.put<double>(2.5);
  w.put(Pod{3, 4.5});
  w.put_vector(std::vector<double>{1.0, 2.0, 3.0});
  w.put_vector(std::vector<std::uint16_t>{});
  w.put_string("hello");
  const std::vector<std::uint8_t> bytes = w.take();

  dem::ByteReader r(bytes);
  CHECK(r.get<std::int32_t>() == -7);
  CHECK(r.get<double>() == 2.5);
  const Pod pod = r.get<Pod>();
  CHECK(pod.a == 3);
  CHECK(pod.b == 4.5);
  CHECK(r.get_vector<double>() == std::vector<double>{1.0, 2.0, 3.0});
  CHECK(r.get_vector<std::uint16_t>().empty());
  CHECK(r.get_string() == "hello");
  CHECK(r.at_end());
  CHECK_NOTHROW(r.expect_end());
  CHECK_THROWS_AS(r.get<std::uint8_t>(), CheckpointError);

  // Overruns: a short scalar, and a vector whose count claims more than there is (including absurd counts).
  dem::ByteReader r2(bytes.data(), 2);
  CHECK_THROWS_WITH(r2.get<std::int32_t>(), Catch::Contains("overrun"));
  dem::ByteWriter w3;
  w3.put<std::uint64_t>(1000);
  w3.put<double>(1.0);
  const auto b3 = w3.take();
  dem::ByteReader r3(b3);
  CHECK_THROWS_AS(r3.get_vector<double>(), CheckpointError);
  dem::ByteWriter w4;
  w4.put<std::uint64_t>(~std::uint64_t{0});
  const auto b4 = w4.take();
  dem::ByteReader r4(b4);
  CHECK_THROWS_AS(r4.get_vector<double>(), CheckpointError);
  dem::ByteReader r5(b4);
  CHECK_THROWS_AS(r5.get_string(), CheckpointError);
  // Left-over bytes are detectable.
  dem::ByteReader r6(bytes);
  r6.get<std::int32_t>();
  CHECK_THROWS_AS(r6.expect_end(), CheckpointError);
}

TEST_CASE("a payload written with ByteWriter survives a checkpoint", "[checkpoint]") {
  TempDir d;
  const std::string p = d.file("payload.ckpt");
  dem::ByteWriter w;
  w.put<std::int64_t>(42);
  w.put_vector(std::vector<float>{0.5f, -1.25f});
  dem::write_checkpoint(p, sample_header(), w.bytes());
  const auto data = dem::read_checkpoint(p, kSchema, kDeck);
  dem::ByteReader r(data.payload);
  CHECK(r.get<std::int64_t>() == 42);
  CHECK(r.get_vector<float>() == std::vector<float>{0.5f, -1.25f});
  r.expect_end();
}
