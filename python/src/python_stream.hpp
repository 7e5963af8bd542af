// A std::ostream whose lines go to Python's sys.stdout (docs/DESIGN.md section 14), so that a
// run's progress shows where Python prints (a notebook's cell, pytest's capture) and not on
// the process's file descriptor 1. Each complete line takes the GIL for its write; the run
// itself trains with the GIL released.
#pragma once

#include <ostream>
#include <streambuf>
#include <string>

namespace gladius::python {

class PythonStdoutBuffer final : public std::streambuf {
 public:
  ~PythonStdoutBuffer() override;

 protected:
  int_type overflow(int_type ch) override;
  int sync() override;

 private:
  void flush_line();
  std::string line_;
};

// Swallows everything (a quiet run).
class NullBuffer final : public std::streambuf {
 protected:
  int_type overflow(int_type ch) override { return traits_type::not_eof(ch); }
};

}  // namespace gladius::python
