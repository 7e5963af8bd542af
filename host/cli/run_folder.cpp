#include "host/cli/run_folder.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <iostream>
#include <regex>
#include <stdexcept>

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof(name) - 1) != 0) return "unknown";
  return name;
}

// The whole content of an open file, from its start ("" when it cannot be read).
std::string read_all(int fd) {
  std::string text;
  char buffer[512];
  if (::lseek(fd, 0, SEEK_SET) < 0) return text;
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof(buffer));
    if (n <= 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

// A lock file's "pid N host H" line: the pid, or 0 when the text is not one.
long holder_pid(const std::string& text, std::string* host) {
  static const std::regex kLine(R"(pid (\d{1,9}) host (\S+))");
  std::smatch m;
  if (!std::regex_match(text, m, kLine)) return 0;
  *host = m[2].str();
  return std::stol(m[1].str());
}

// Whether process `pid` of this host is running (a kill(2) probe that sends nothing).
bool process_running(long pid) {
  return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM);
}

bool same_file(int fd, const fs::path& path) {
  struct stat opened {
  }, named{};
  return ::fstat(fd, &opened) == 0 && ::stat(path.c_str(), &named) == 0 &&
         opened.st_dev == named.st_dev && opened.st_ino == named.st_ino;
}

}  // namespace

RunFolderLock::RunFolderLock(const fs::path& dir, const std::string& flag,
                             const std::string& file_name) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw std::runtime_error(flag + " " + dir.string() + ": cannot create the folder (" +
                             (ec ? ec.message() : "it is not a folder") + ")");
  }
  file_ = dir / file_name;
  // A holder removes the file as it ends: the file this process locked must still be the one
  // that the name points to, or another process may already hold a new one; then try again.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw std::runtime_error(flag + " " + dir.string() + ": cannot create the lock file " +
                               file_.string() + " (" + std::strerror(errno) +
                               "); is the folder writable?");
    }
    const bool locked = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
    const int lock_error = errno;
    std::string host;
    const std::string text = read_all(fd);
    const long pid = holder_pid(text, &host);
    const bool this_host = host == host_name();
    // A file system without flock(2) support: fall back on the pid, on this host only.
    const bool unsupported = !locked && lock_error != EWOULDBLOCK;
    if ((!locked && !unsupported) || (unsupported && this_host && process_running(pid))) {
      ::close(fd);
      throw std::runtime_error(
          flag + " " + dir.string() + " is in use by another gladius run (" +
          (pid > 0 ? "process " + std::to_string(pid) + " on " + host : "lock " + file_.string()) +
          "); wait for it to end or choose another folder");
    }
    if (locked && !same_file(fd, file_)) {
      ::close(fd);
      continue;
    }
    if (pid > 0) {
      std::cout << "note: taking over " << file_.string() << ", left by process " << pid << " on "
                << host << ", which is no longer running\n";
    }
    const std::string line =
        "pid " + std::to_string(static_cast<long>(::getpid())) + " host " + host_name() + "\n";
    if (::ftruncate(fd, 0) != 0 ||
        ::pwrite(fd, line.data(), line.size(), 0) != static_cast<ssize_t>(line.size())) {
      const std::string reason = std::strerror(errno);
      ::close(fd);
      throw std::runtime_error(file_.string() + ": cannot write the lock file (" + reason + ")");
    }
    fd_ = fd;
    return;
  }
  throw std::runtime_error(flag + " " + dir.string() +
                           ": its lock file keeps changing; is another run starting there?");
}

RunFolderLock::~RunFolderLock() {
  if (fd_ < 0) return;
  // Removed before it is unlocked, so a waiting process that then locks it sees the file gone.
  ::unlink(file_.c_str());
  ::close(fd_);
}

bool is_train_output(const std::string& name) {
  static const std::regex kOutput(
      R"((checkpoint-\d+\.gckpt|metrics\.csv|metrics\.jsonl|run\.json)(\.tmp\.\d+)?)");
  return std::regex_match(name, kOutput);
}

bool holds_train_run(const fs::path& dir) {
  static const std::regex kRun(R"(checkpoint-\d+\.gckpt|metrics\.csv|metrics\.jsonl)");
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (std::regex_match(entry.path().filename().string(), kRun)) return true;
  }
  return false;
}

std::size_t remove_train_outputs(const fs::path& dir) {
  std::vector<fs::path> doomed;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (is_train_output(entry.path().filename().string())) doomed.push_back(entry.path());
  }
  if (ec) {
    throw std::runtime_error(dir.string() + ": the run folder cannot be listed (" + ec.message() +
                             ")");
  }
  for (const fs::path& file : doomed) {
    fs::remove(file, ec);
    if (ec) {
      throw std::runtime_error(file.string() + ": cannot remove the earlier run's file (" +
                               ec.message() + ")");
    }
  }
  return doomed.size();
}

std::vector<fs::path> remove_stale_temporaries(const fs::path& dir) {
  static const std::regex kTemporary(R"(.+\.tmp\.\d+)");
  std::vector<fs::path> removed;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!std::regex_match(entry.path().filename().string(), kTemporary)) continue;
    if (!entry.is_regular_file(ec)) continue;
    const std::uintmax_t bytes = entry.file_size(ec);
    removed.push_back(entry.path());
    std::cout << "note: removing " << entry.path().string() << " (" << (ec ? 0 : bytes)
              << " bytes), the temporary of a write that was interrupted\n";
  }
  for (const fs::path& file : removed) {
    fs::remove(file, ec);
    if (ec) {
      throw std::runtime_error(file.string() + ": cannot remove the stale temporary (" +
                               ec.message() + ")");
    }
  }
  return removed;
}

}  // namespace gladius::cli
