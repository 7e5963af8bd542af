#include "host/cli/invocation.hpp"

#include <ctime>

namespace gladius::cli {
namespace {

// Written before a command or a Python training run starts, and only read while it runs.
std::vector<std::string>& arguments() {
  static std::vector<std::string> value;
  return value;
}

std::string& started_at() {
  static std::string value;
  return value;
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  if (::gmtime_r(&now, &utc) == nullptr) return "";
  char text[32];
  const std::size_t n = std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return std::string(text, n);
}

}  // namespace

void record_invocation(int argc, const char* const* argv) {
  arguments().assign(argv, argv + argc);
  started_at() = utc_now();
}

const std::vector<std::string>& invocation_arguments() {
  return arguments();
}

const std::string& invocation_started_at() {
  return started_at();
}

}  // namespace gladius::cli
