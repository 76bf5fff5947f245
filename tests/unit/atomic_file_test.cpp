// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/io/atomic_file.hpp"

#include <algorithm>
#include <csignal>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
namespace uio = undergrowth::io;

namespace {

class TempDir : public undergrowth::testing::TempDir {
 public:
  TempDir() : undergrowth::testing::TempDir("undergrowth_atomic_file_test_") {}
};

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_plain(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
  REQUIRE(out.good());
}

std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Makes write(2) fail with EFBIG beyond `bytes` while alive (SIGXFSZ ignored).
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    REQUIRE(::getrlimit(RLIMIT_FSIZE, &saved_) == 0);
    previous_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit = saved_;
    limit.rlim_cur = bytes;
    REQUIRE(::setrlimit(RLIMIT_FSIZE, &limit) == 0);
  }
  ~FileSizeLimit() {
    ::setrlimit(RLIMIT_FSIZE, &saved_);
    std::signal(SIGXFSZ, previous_handler_);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit saved_{};
  void (*previous_handler_)(int) = SIG_DFL;
};

}  // namespace

TEST_CASE("Atomic write creates, replaces, and leaves nothing else behind", "[atomic_file]") {
  TempDir dir;
  const fs::path file = dir / "out.txt";
  uio::write_file_atomically(file, std::string("first"));
  CHECK(read_text(file) == "first");
  uio::write_file_atomically(file, std::string("second, longer"));
  CHECK(read_text(file) == "second, longer");
  CHECK(entries(dir.path()) == std::vector<std::string>{"out.txt"});
  // Created 0644 (less the umask), like any ordinary output file.
  struct stat st {};
  REQUIRE(::stat(file.c_str(), &st) == 0);
  const mode_t mask = ::umask(0);
  ::umask(mask);
  CHECK((st.st_mode & 0777) == (0644 & ~mask));
}

TEST_CASE("Symlinks planted at the old predictable temporary names are never followed",
          "[atomic_file]") {
  TempDir dir;
  const fs::path victim = dir / "victim.txt";
  write_plain(victim, "precious");
  const fs::path file = dir / "height_model.txt";
  // What HeightModel::save and the apps helper used to write through.
  const std::vector<fs::path> planted = {
      fs::path(file.string() + ".tmp"),
      fs::path(file.string() + ".tmp-" + std::to_string(static_cast<long long>(::getpid())))};
  for (const fs::path& link : planted) fs::create_symlink(victim, link);
  uio::write_file_atomically(file, std::string("model"));
  CHECK(read_text(victim) == "precious");
  CHECK(read_text(file) == "model");
  for (const fs::path& link : planted) CHECK(fs::is_symlink(fs::symlink_status(link)));
}

TEST_CASE("A symlink at the temporary name drawn is skipped for the next name", "[atomic_file]") {
  TempDir dir;
  const fs::path victim = dir / "victim.txt";
  write_plain(victim, "precious");
  const fs::path file = dir / "out.txt";
  const fs::path taken = dir / "out.txt.tmp-planted";
  fs::create_symlink(victim, taken);
  SECTION("the next name is used") {
    std::vector<std::string> names = {"planted", "planted", "fresh"};
    std::size_t next = 0;
    {
      uio::AtomicFile out(file, [&] { return names.at(next++); });
      CHECK(next == 3);
      CHECK(out.temporary_path() == dir / "out.txt.tmp-fresh");
      out.write("data", 4);
      out.commit();
    }
    CHECK(read_text(victim) == "precious");
    CHECK(read_text(file) == "data");
    CHECK(fs::is_symlink(fs::symlink_status(taken)));
    CHECK(entries(dir.path()) ==
          std::vector<std::string>{"out.txt", "out.txt.tmp-planted", "victim.txt"});
  }
  SECTION("only taken names: an error naming the file, nothing written") {
    try {
      uio::AtomicFile out(file, [] { return std::string("planted"); });
      FAIL("no exception");
    } catch (const std::runtime_error& e) {
      CHECK_THAT(e.what(), Catch::StartsWith(file.string() + ": "));
      CHECK_THAT(e.what(), Catch::Contains("no free temporary file name"));
    }
    CHECK(read_text(victim) == "precious");
    CHECK_FALSE(fs::exists(file));
  }
}

TEST_CASE("Temporary names are unpredictable and beside the target", "[atomic_file]") {
  TempDir dir;
  const fs::path file = dir / "out.txt";
  uio::AtomicFile a(file);
  uio::AtomicFile b(file);
  CHECK(a.temporary_path().parent_path() == dir.path());
  CHECK(a.temporary_path().filename().string().rfind("out.txt.tmp-", 0) == 0);
  CHECK(a.temporary_path().filename().string().size() == std::string("out.txt.tmp-").size() + 16);
  CHECK(a.temporary_path() != b.temporary_path());
  CHECK(a.temporary_path().string().find(std::to_string(::getpid())) == std::string::npos);
}

TEST_CASE("A failing write leaves the old file intact and no temporary file", "[atomic_file]") {
  TempDir dir;
  const fs::path file = dir / "out.txt";
  uio::write_file_atomically(file, std::string("old"));
  const std::string big(4096, 'x');
  try {
    const FileSizeLimit limit(1000);  // the write fails with EFBIG after 1000 bytes
    uio::write_file_atomically(file, big);
    FAIL("no exception");
  } catch (const std::runtime_error& e) {
    CHECK_THAT(e.what(), Catch::StartsWith(file.string() + ": "));
    CHECK_THAT(e.what(), Catch::Contains("write error"));
  }
  CHECK(read_text(file) == "old");
  CHECK(entries(dir.path()) == std::vector<std::string>{"out.txt"});
}

TEST_CASE("A writer that throws or swaps the temporary file commits nothing", "[atomic_file]") {
  TempDir dir;
  const fs::path file = dir / "out.txt";
  uio::write_file_atomically(file, std::string("old"));
  CHECK_THROWS_WITH(uio::write_file_atomically(file,
                                               [](const fs::path& tmp) {
                                                 write_plain(tmp, "half");
                                                 throw std::runtime_error("disk on fire");
                                               }),
                    "disk on fire");
  CHECK(read_text(file) == "old");
  CHECK(entries(dir.path()) == std::vector<std::string>{"out.txt"});
  // Someone replaces the temporary name during the write: the replacement is not committed.
  const fs::path victim = dir / "victim.txt";
  write_plain(victim, "precious");
  CHECK_THROWS_WITH(uio::write_file_atomically(file,
                                               [&](const fs::path& tmp) {
                                                 fs::remove(tmp);
                                                 fs::create_symlink(victim, tmp);
                                               }),
                    Catch::Contains("was replaced or removed during the write"));
  CHECK(read_text(file) == "old");
  CHECK(read_text(victim) == "precious");
  CHECK(entries(dir.path()) == std::vector<std::string>{"out.txt", "victim.txt"});
}

TEST_CASE("An unwritable folder gives an error naming the file", "[atomic_file]") {
  TempDir dir;
  const fs::path file = dir / "no" / "such" / "out.txt";
  CHECK_THROWS_WITH(uio::write_file_atomically(file, std::string("x")),
                    Catch::StartsWith(file.string() + ": cannot open for writing"));
}
