# The Python package gladius (docs/DESIGN.md section 14): the extension module gladius._gladius,
# built from the same targets as the driver, and the pure-Python layer in python/gladius/.
#
# In a plain build tree (cmake -DGLADIUS_PYTHON=ON) the package is assembled in
# <build>/python/gladius, importable with PYTHONPATH=<build>/python. Under scikit-build-core
# (pip install .) the module, and the driver, install into the wheel as component "python".
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
if(NOT nanobind_DIR AND NOT nanobind_ROOT)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE nanobind_found)
  if(NOT nanobind_found EQUAL 0)
    message(FATAL_ERROR "GLADIUS_PYTHON needs nanobind for ${Python_EXECUTABLE}: "
                        "pip install nanobind (or pass -Dnanobind_DIR=...)")
  endif()
endif()
find_package(nanobind CONFIG REQUIRED)

set(gladius_python_package_dir ${PROJECT_BINARY_DIR}/python/gladius)
nanobind_add_module(gladius_python NB_STATIC NOMINSIZE
  src/module.cpp
  src/train_binding.cpp
  src/model_binding.cpp
  src/env_binding.cpp
  src/python_stream.cpp)
set_target_properties(gladius_python PROPERTIES OUTPUT_NAME _gladius
                      LIBRARY_OUTPUT_DIRECTORY ${gladius_python_package_dir})
target_include_directories(gladius_python PRIVATE ${PROJECT_SOURCE_DIR}
                           ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(gladius_python PRIVATE gladius_train_run gladius_lib Eigen3::Eigen)
# nanobind's headers (and Python's) as system headers: the project's warnings are for its code.
set_target_properties(nanobind-static PROPERTIES SYSTEM ON)
gladius_warnings(gladius_python)

# The pure-Python files beside the module in the build tree, refreshed on every build.
file(GLOB gladius_python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gladius/*.py)
set(gladius_python_copies)
foreach(source IN LISTS gladius_python_sources)
  get_filename_component(name ${source} NAME)
  add_custom_command(OUTPUT ${gladius_python_package_dir}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source}
                             ${gladius_python_package_dir}/${name}
                     DEPENDS ${source} VERBATIM)
  list(APPEND gladius_python_copies ${gladius_python_package_dir}/${name})
endforeach()
add_custom_target(gladius_python_files ALL DEPENDS ${gladius_python_copies})
add_dependencies(gladius_python gladius_python_files)

if(SKBUILD)
  # scikit-build-core puts python/gladius/*.py into the wheel (pyproject.toml); CMake adds the
  # module beside them, and the driver on the environment's PATH.
  install(TARGETS gladius_python LIBRARY DESTINATION gladius COMPONENT python)
  install(TARGETS gladius_cli RUNTIME DESTINATION ${SKBUILD_SCRIPTS_DIR} COMPONENT python)
endif()
