// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Shared by the libFuzzer harnesses: the input written to a file in a per-process temp folder,
/// and the contracts every reader keeps (docs/fuzzing.md). A broken contract aborts, which
/// libFuzzer reports as a finding with the input that caused it.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include <unistd.h>

namespace undergrowth::fuzz {

/// Prints `what` and aborts: a finding.
[[noreturn]] inline void fail(const std::string& what) {
  std::fprintf(stderr, "fuzz contract broken: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

/// $TMPDIR/undergrowth-fuzz-<pid>/, created on first use and removed at exit.
inline const std::filesystem::path& temp_dir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d =
        std::filesystem::temp_directory_path() / ("undergrowth-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(temp_dir(), ec);
    });
    return d;
  }();
  return dir;
}

/// Writes the bytes to `path` (replacing it).
inline void write_bytes(const std::filesystem::path& path,
                        const std::uint8_t* data,
                        std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) fail("cannot write " + path.string());
}

/// Writes the input to temp_dir() / name and returns that path.
inline std::filesystem::path input_file(const std::string& name,
                                        const std::uint8_t* data,
                                        std::size_t size) {
  const std::filesystem::path path = temp_dir() / name;
  write_bytes(path, data, size);
  return path;
}

/// The exception contract: only std::runtime_error or std::invalid_argument (or a type derived
/// from them), with a message that starts with `prefix` (the file's path). Call from a catch(...)
/// block.
inline void check_current_exception(const std::string& prefix) {
  try {
    throw;
  } catch (const std::invalid_argument& e) {
    if (std::string(e.what()).rfind(prefix, 0) != 0) {
      fail("std::invalid_argument not starting with '" + prefix + "': " + e.what());
    }
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()).rfind(prefix, 0) != 0) {
      fail("std::runtime_error not starting with '" + prefix + "': " + e.what());
    }
  } catch (const std::exception& e) {
    fail(std::string("undocumented exception type: ") + e.what());
  } catch (...) {
    fail("exception not derived from std::exception");
  }
}

}  // namespace undergrowth::fuzz
