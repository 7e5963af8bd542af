#include "python_stream.hpp"

#include <nanobind/nanobind.h>

namespace nb = nanobind;

namespace gladius::python {

PythonStdoutBuffer::~PythonStdoutBuffer() {
  if (!line_.empty()) flush_line();
}

PythonStdoutBuffer::int_type PythonStdoutBuffer::overflow(int_type ch) {
  if (traits_type::eq_int_type(ch, traits_type::eof())) return traits_type::not_eof(ch);
  line_.push_back(traits_type::to_char_type(ch));
  if (ch == '\n') flush_line();
  return ch;
}

int PythonStdoutBuffer::sync() {
  if (!line_.empty()) flush_line();
  return 0;
}

void PythonStdoutBuffer::flush_line() {
  nb::gil_scoped_acquire gil;
  // Progress output must never stop a run: a sys.stdout that fails (closed, replaced by an
  // object without write) loses the line, and Python reports the error as unraisable.
  try {
    nb::module_::import_("sys").attr("stdout").attr("write")(nb::str(line_.data(), line_.size()));
  } catch (nb::python_error& e) {
    e.discard_as_unraisable("gladius: writing a progress line to sys.stdout");
  }
  line_.clear();
}

}  // namespace gladius::python
