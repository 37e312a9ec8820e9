# The Python package `lapmesh` (docs/python.md): the pure-Python package python/lapmesh/ (the
# client for the service needs nothing else) and the compiled module _lapmesh (pybind11) beside
# it, assembled in <build>/python/lapmesh/ so that PYTHONPATH=<build>/python imports the build.
# Debian's python3 (the one python3-numpy and python3-scipy belong to), not another one first on
# PATH; -DPython_EXECUTABLE=... chooses another.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the python the package is built for")
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 REQUIRED CONFIG)

# The libraries the module links into a shared object need position-independent code.
set_target_properties(lapmesh_core lapmesh_requests lapmesh_cli
                      PROPERTIES POSITION_INDEPENDENT_CODE ON)
set(LAPMESH_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/lapmesh)
# NO_EXTRAS: no link-time optimisation of all of core into the module (a long serial link).
pybind11_add_module(_lapmesh MODULE NO_EXTRAS src/module.cpp)
set_target_properties(_lapmesh PROPERTIES CXX_VISIBILITY_PRESET hidden)
target_link_libraries(_lapmesh PRIVATE lapmesh_cli lapmesh_requests)
set_target_properties(_lapmesh PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${LAPMESH_PYTHON_PACKAGE_DIR})

# The pure-Python files, copied beside the module whenever they change.
file(GLOB LAPMESH_PYTHON_FILES CONFIGURE_DEPENDS lapmesh/*.py lapmesh/*.pyi lapmesh/py.typed)
set(copied "")
foreach(file ${LAPMESH_PYTHON_FILES})
  get_filename_component(name ${file} NAME)
  add_custom_command(OUTPUT ${LAPMESH_PYTHON_PACKAGE_DIR}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy ${file} ${LAPMESH_PYTHON_PACKAGE_DIR}/${name}
                     DEPENDS ${file} VERBATIM)
  list(APPEND copied ${LAPMESH_PYTHON_PACKAGE_DIR}/${name})
endforeach()
# The version, from project(VERSION) as the CLI's and the package config's.
file(CONFIGURE OUTPUT ${LAPMESH_PYTHON_PACKAGE_DIR}/_version.py
     CONTENT "__version__ = \"${PROJECT_VERSION}\"\n")
add_custom_target(lapmesh_python ALL DEPENDS ${copied} _lapmesh)

# `cmake --install` puts the package in PREFIX/LAPMESH_PYTHON_INSTALL_DIR: by default
# lib/python3.X/dist-packages, which Debian's python3 searches for the default prefix
# /usr/local; for another prefix, PYTHONPATH=PREFIX/lib/python3.X/dist-packages.
set(LAPMESH_PYTHON_INSTALL_DIR
    "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "where cmake --install puts the Python package (relative: under the prefix)")
install(TARGETS _lapmesh LIBRARY DESTINATION ${LAPMESH_PYTHON_INSTALL_DIR}/lapmesh
        COMPONENT python)
install(FILES ${LAPMESH_PYTHON_FILES} ${LAPMESH_PYTHON_PACKAGE_DIR}/_version.py
        DESTINATION ${LAPMESH_PYTHON_INSTALL_DIR}/lapmesh COMPONENT python)

# pytest, one CTest entry per tests/test_*.py, on the package as built (PYTHONPATH) and the real
# lapmesh binary; python_install checks the installed package.
if(LAPMESH_TESTS)
  file(GLOB LAPMESH_PYTHON_TESTS CONFIGURE_DEPENDS tests/test_*.py)
  set(env "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}" "PYTHONDONTWRITEBYTECODE=1"
          "LAPMESH_BINARY=$<TARGET_FILE:lapmesh>" "LAPMESH_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
          "LAPMESH_TEST_DATA_DIR=${LAPMESH_TEST_DATA_DIR}")
  foreach(test ${LAPMESH_PYTHON_TESTS})
    get_filename_component(name ${test} NAME_WE)
    add_test(NAME python_${name}
             COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider -rs ${test})
    # A run that collects no test fails (pytest's exit status 5 is a failure too).
    set_tests_properties(python_${name} PROPERTIES TIMEOUT 300 ENVIRONMENT "${env}"
                         FAIL_REGULAR_EXPRESSION "no tests ran")
  endforeach()
  add_test(NAME python_install
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/run_install_test.sh ${CMAKE_BINARY_DIR}
                   ${Python_EXECUTABLE} ${LAPMESH_PYTHON_INSTALL_DIR})
  set_tests_properties(python_install PROPERTIES TIMEOUT 300)
endif()
