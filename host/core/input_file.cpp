#include "host/core/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace gladius {
namespace {

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw std::runtime_error(file.string() + ": " + what);
}

// What a non-regular file is, in the words `ls -l` users know.
std::string kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  return "not a regular file";
}

// Closes the descriptor on every exit path.
class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  Descriptor(Descriptor&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  Descriptor& operator=(Descriptor&&) = delete;
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }

 private:
  int fd_;
};

// Opens without blocking (O_NONBLOCK: a FIFO with no writer would otherwise hang the open) and
// refuses anything but a regular file. Returns the descriptor and fills `size`.
Descriptor open_regular(const std::filesystem::path& file, const std::string& role,
                        std::uintmax_t& size) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) {
    const int error = errno;
    if (error == ENOENT) fail(file, "does not exist; pass an existing " + role);
    if (error == EACCES || error == EPERM) {
      fail(file, "permission denied: the " + role +
                     " cannot be read by this user (check the file's permissions)");
    }
    fail(file, "cannot be opened as the " + role + " (" + std::strerror(error) + ")");
  }
  Descriptor owned(fd);
  struct stat info {};
  if (::fstat(fd, &info) != 0) {
    fail(file, "cannot be examined (" + std::string(std::strerror(errno)) + ")");
  }
  if (!S_ISREG(info.st_mode)) {
    fail(file,
         "is " + kind_of(info.st_mode) + ", not a regular file; pass the " + role + " itself");
  }
  size = static_cast<std::uintmax_t>(info.st_size);
  return owned;
}

}  // namespace

std::uintmax_t check_input_file(const std::filesystem::path& file, const std::string& role) {
  std::uintmax_t size = 0;
  open_regular(file, role, size);
  return size;
}

std::string read_input_file(const std::filesystem::path& file, const std::string& role,
                            std::uintmax_t max_bytes) {
  std::uintmax_t size = 0;
  const Descriptor fd = open_regular(file, role, size);
  if (size > max_bytes) {
    fail(file, "is " + std::to_string(size) + " bytes, more than the " + std::to_string(max_bytes) +
                   " bytes a " + role + " may have");
  }
  std::string content(static_cast<std::size_t>(size), '\0');
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::read(fd.get(), content.data() + done, content.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(file, "cannot be read (" + std::string(std::strerror(errno)) + ")");
    if (n == 0) break;  // shrank while being read: keep what is there
    done += static_cast<std::size_t>(n);
  }
  content.resize(done);
  return content;
}

}  // namespace gladius
