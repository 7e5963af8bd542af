# Install rules and the CMake package config, so that another project can
#   find_package(gladius REQUIRED)
#   target_link_libraries(app PRIVATE gladius::gladius)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

install(TARGETS gladius_lib EXPORT gladiusTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS gladius_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/gladius" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES "${PROJECT_BINARY_DIR}/include/gladius/version.hpp"
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/gladius)

set(gladius_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/gladius)
install(EXPORT gladiusTargets NAMESPACE gladius:: DESTINATION ${gladius_cmake_dir})
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/gladiusConfig.cmake.in"
                              "${PROJECT_BINARY_DIR}/gladiusConfig.cmake"
                              INSTALL_DESTINATION ${gladius_cmake_dir})
write_basic_package_version_file("${PROJECT_BINARY_DIR}/gladiusConfigVersion.cmake"
                                 COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/gladiusConfig.cmake"
              "${PROJECT_BINARY_DIR}/gladiusConfigVersion.cmake"
        DESTINATION ${gladius_cmake_dir})
