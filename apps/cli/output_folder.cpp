// SPDX-License-Identifier: BSD-3-Clause
#include "output_folder.hpp"

#include <cerrno>
#include <cstring>
#include <set>
#include <stdexcept>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

#include "run_summary.hpp"

namespace undergrowth::cli {
namespace {

std::runtime_error folder_error(const std::filesystem::path& out, const std::string& problem) {
  return std::runtime_error(out.string() + ": " + problem);
}

/// Removes out/name when it is a regular file or a symbolic link; true when removed.
bool remove_output(const std::filesystem::path& out, const std::string& name) {
  const std::filesystem::path file = out / name;
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::symlink_status(file, ec);
  if (ec || !(std::filesystem::is_regular_file(st) || std::filesystem::is_symlink(st))) {
    return false;
  }
  if (!std::filesystem::remove(file, ec) || ec) {
    throw folder_error(out, "cannot remove the previous run's " + name + " (" +
                                (ec ? ec.message() : std::string("not removed")) + ")");
  }
  return true;
}

/// "<known>.tmp" or "<known>.tmp-<digits>": a temporary file of an interrupted atomic write.
bool is_temporary_of(const std::string& name, const std::string& known) {
  const std::string stem = known + ".tmp";
  if (name.compare(0, stem.size(), stem) != 0) return false;
  if (name.size() == stem.size()) return true;
  if (name[stem.size()] != '-' || name.size() == stem.size() + 1) return false;
  for (std::size_t i = stem.size() + 1; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return false;
  }
  return true;
}

}  // namespace

const std::vector<std::string>& run_output_names() {
  static const std::vector<std::string> names{
      "ground.tif",          "ground_std.tif",   "ground_state.tif", "baseline_mean.tif",
      "baseline_median.tif", "baseline_min.tif", "ground.yaml",      "ground.png",
      "timing.json",         "height_model.txt", "metrics.json",     "poses_vo.txt",
      kSummaryFile};
  return names;
}

std::vector<std::string> prepare_output_folder(const std::filesystem::path& out) {
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(out, ec);
  if (std::filesystem::exists(st)) {
    if (!std::filesystem::is_directory(st)) {
      throw folder_error(out, "the output folder exists and is not a directory");
    }
  } else {
    std::filesystem::create_directories(out, ec);
    if (ec) throw folder_error(out, "cannot create the output folder (" + ec.message() + ")");
  }
  // Writable? Create and remove a probe (exclusive, not following links).
  const std::filesystem::path probe =
      out / (".undergrowth-probe-" + std::to_string(static_cast<long long>(::getpid())));
  const int fd = ::open(probe.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) {
    throw folder_error(out, std::string("cannot create files in the output folder (") +
                                std::strerror(errno) + ")");
  }
  ::close(fd);
  ::unlink(probe.c_str());

  std::vector<std::string> removed;
  const std::vector<std::string> listed = manifest_files(out / kSummaryFile);
  if (remove_output(out, kSummaryFile)) removed.emplace_back(kSummaryFile);
  std::set<std::string> candidates(listed.begin(), listed.end());
  candidates.insert(run_output_names().begin(), run_output_names().end());
  for (const std::string& name : candidates) {
    if (remove_output(out, name)) removed.push_back(name);
  }
  std::vector<std::string> temporaries;
  for (const std::filesystem::directory_entry& entry :
       std::filesystem::directory_iterator(out, ec)) {
    const std::string name = entry.path().filename().string();
    for (const std::string& known : run_output_names()) {
      if (is_temporary_of(name, known)) temporaries.push_back(name);
    }
  }
  if (ec) throw folder_error(out, "cannot list the output folder (" + ec.message() + ")");
  for (const std::string& name : temporaries) {
    if (remove_output(out, name)) removed.push_back(name);
  }
  return removed;
}

}  // namespace undergrowth::cli
