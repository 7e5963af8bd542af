// Runs the built `gladius` binary in a shell and captures its exit code, stdout and stderr.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace gladius::test {

struct CliResult {
  int exit_code = -1;
  std::string out, err;
  int err_lines() const {
    int n = 0;
    for (char c : err) n += c == '\n';
    return n;
  }
};

inline std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A path as one shell word.
inline std::string quoted(const std::filesystem::path& p) {
  return "'" + p.string() + "'";
}

// `args` is appended to the binary's path as shell words; `launcher` (shell words too, e.g.
// "setpriv --reuid=65534 ...") is put before it.
inline CliResult run_cli(const std::string& args, const std::filesystem::path& scratch,
                         const std::string& launcher = "") {
  const auto out = scratch / "cli.stdout", err = scratch / "cli.stderr";
  const std::string command = launcher + " '" + GLADIUS_CLI_PATH + "' " + args + " >'" +
                              out.string() + "' 2>'" + err.string() + "'";
  const int status = std::system(command.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

// A fresh folder for one test, removed when it goes out of scope.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("gladius-test-" + name + "-" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace gladius::test
