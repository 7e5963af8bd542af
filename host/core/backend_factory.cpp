#include <stdexcept>
#include <string>

#include "gladius/backend.hpp"

namespace gladius {

#if !defined(GLADIUS_HAVE_CUDA)
std::unique_ptr<Backend> make_cuda_backend(int /*device*/) {
  throw std::runtime_error(
      "this gladius was built without CUDA: reconfigure with -DGLADIUS_CUDA=ON on a machine "
      "with the CUDA toolkit, or use --backend cpu");
}
bool cuda_available() {
  return false;
}
#endif

std::unique_ptr<Backend> make_backend(std::string_view name) {
  if (name == "cpu") return make_cpu_backend();
  if (name == "cuda") return make_cuda_backend();
  throw std::invalid_argument("unknown backend '" + std::string(name) +
                              "': expected 'cpu' or 'cuda'");
}

}  // namespace gladius
