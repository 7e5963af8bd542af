// The parts of the extension module gladius._gladius (docs/DESIGN.md section 14), one per file.
#pragma once

#include <nanobind/nanobind.h>

namespace gladius::python {

void bind_train(nanobind::module_& m);  // train_binding.cpp
void bind_model(nanobind::module_& m);  // model_binding.cpp
void bind_env(nanobind::module_& m);    // env_binding.cpp

}  // namespace gladius::python
