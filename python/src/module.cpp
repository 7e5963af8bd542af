// The extension module behind the Python package gladius (python/gladius/, docs/DESIGN.md
// section 14): training, trained networks and environments.
#include <nanobind/nanobind.h>

#include "bindings.hpp"
#include "gladius/version.hpp"

NB_MODULE(_gladius, m) {
  m.doc() = "gladius: Off-GLADIUS offline reinforcement learning (the C++ library)";
  m.attr("__version__") = GLADIUS_VERSION_STRING;
  gladius::python::bind_train(m);
  gladius::python::bind_model(m);
  gladius::python::bind_env(m);
}
