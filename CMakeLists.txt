cmake_minimum_required(VERSION 3.20)
project(lapmesh VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LAPMESH_SANITIZE "Build everything with AddressSanitizer and UBSan" OFF)
option(LAPMESH_BENCHMARKS "Build the Google Benchmark executables" ON)
option(LAPMESH_TESTS "Build the tests (GoogleTest) and register the CTest entries" ON)
option(LAPMESH_PYTHON "Build the Python package (python/, docs/python.md)" ON)
# Test meshes and independent reference values live in the repository (tests/data/README.md).
set(LAPMESH_TEST_DATA_DIR "${CMAKE_SOURCE_DIR}/tests/data")

add_compile_options(-Wall -Wextra)
if(LAPMESH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spectra REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(draco REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED)

# SuiteSparse 5 ships no CMake package: CHOLMOD and SuiteSparse_config are found by hand.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)

find_path(HTTPLIB_INCLUDE_DIR httplib.h REQUIRED)
find_library(HTTPLIB_LIBRARY cpp-httplib REQUIRED)

include(GNUInstallDirs)
add_subdirectory(core)
add_subdirectory(requests)
add_subdirectory(server)
add_subdirectory(cli)
if(LAPMESH_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LAPMESH_BENCHMARKS)
  add_subdirectory(bench)
endif()
# An extension built with -fsanitize cannot be loaded into an uninstrumented python, so the
# sanitizer build leaves the Python package out (its tests run in the Release build).
if(LAPMESH_PYTHON AND NOT LAPMESH_SANITIZE)
  add_subdirectory(python)
endif()

# `cmake --install` puts the lapmesh binary, lapmesh::core (library, public headers) and a
# package config in the prefix, so another CMake project can find_package(lapmesh).
include(CMakePackageConfigHelpers)
install(TARGETS lapmesh RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS lapmesh_core EXPORT lapmeshTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY core/include/lapmesh DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(LAPMESH_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/lapmesh)
install(EXPORT lapmeshTargets NAMESPACE lapmesh:: DESTINATION ${LAPMESH_CMAKE_DIR})
configure_package_config_file(cmake/lapmeshConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/lapmeshConfig.cmake INSTALL_DESTINATION ${LAPMESH_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lapmeshConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lapmeshConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/lapmeshConfigVersion.cmake
        DESTINATION ${LAPMESH_CMAKE_DIR})
