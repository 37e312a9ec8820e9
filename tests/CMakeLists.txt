find_package(GTest REQUIRED)
include(GoogleTest)

# Shared helpers (support.h); tests link what they test and nothing more. The paths tests read
# come from the environment at run time (lapmesh_test_environment), not compile definitions: an
# object naming no checkout path is the same in every worktree and clone, so ccache shares it.
add_library(lapmesh_test_support INTERFACE)
target_include_directories(lapmesh_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lapmesh_test_support INTERFACE nlohmann_json::nlohmann_json GTest::gtest)
add_library(lapmesh_test_main STATIC test_main.cpp)
target_link_libraries(lapmesh_test_main PUBLIC lapmesh::core GTest::gtest)

# What every test finds in its environment (support.h: test_data_dir(), source_dir()).
set(LAPMESH_TEST_ENVIRONMENT
    "LAPMESH_SOURCE_DIR=${CMAKE_SOURCE_DIR}" "LAPMESH_TEST_DATA_DIR=${LAPMESH_TEST_DATA_DIR}")

# Sets ENVIRONMENT (LAPMESH_TEST_ENVIRONMENT and the given VAR=value entries) on every CTest entry
# gtest_discover_tests found in executable NAME. Through a file CTest includes after the list of
# discovered tests (NAME_TESTS), because gtest_discover_tests' PROPERTIES cannot carry a list.
function(lapmesh_test_environment name)
  set(environment ${LAPMESH_TEST_ENVIRONMENT} ${ARGN})
  set(script ${CMAKE_CURRENT_BINARY_DIR}/${name}_environment.cmake)
  file(GENERATE OUTPUT ${script} CONTENT
       "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES ENVIRONMENT \"${environment}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
endfunction()

# One executable per FOLDER/test_*.cpp linked with the given libraries; every TEST becomes its
# own CTest entry.
function(lapmesh_gtests folder)
  file(GLOB sources CONFIGURE_DEPENDS ${folder}/test_*.cpp)
  foreach(source ${sources})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE lapmesh_test_main lapmesh_test_support ${ARGN})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
    list(APPEND LAPMESH_GTESTS ${name})
  endforeach()
  set(LAPMESH_GTESTS ${LAPMESH_GTESTS} PARENT_SCOPE)
endfunction()

lapmesh_gtests(core lapmesh::core)
lapmesh_gtests(io lapmesh::core)
lapmesh_gtests(server lapmesh_server)
lapmesh_gtests(requests lapmesh_requests lapmesh_cli)
foreach(name ${LAPMESH_GTESTS})
  lapmesh_test_environment(${name})
endforeach()
set(LAPMESH_GTESTS "")
lapmesh_gtests(cli lapmesh_server)
foreach(name ${LAPMESH_GTESTS})  # these run the binary (cli_support.h: lapmesh_binary())
  add_dependencies(${name} lapmesh)
  target_include_directories(${name} PRIVATE cli)
  lapmesh_test_environment(${name} "LAPMESH_BINARY=$<TARGET_FILE:lapmesh>")
endforeach()
# White-box tests of core's internals (the BLAS split, the Cholesky solves, the eigensolver's
# in-place sort and its schedule, the format readers, the report split in parts).
target_include_directories(test_linear_algebra PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
target_include_directories(test_permutation PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
target_include_directories(test_block_krylov_schur PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
target_include_directories(test_io_fuzz PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
target_include_directories(test_parallel_read PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
target_include_directories(test_report PRIVATE ${CMAKE_SOURCE_DIR}/core/src)

# Node's test runner on the real `lapmesh serve` binary: one CTest entry PREFIX_NAME per
# FOLDER/NAME.test.mjs, with the paths the tests read in the environment (plus EXTRA_ENV).
function(lapmesh_node_tests prefix folder extra_env)
  file(GLOB scripts CONFIGURE_DEPENDS ${folder}/*.test.mjs)
  foreach(script ${scripts})
    get_filename_component(name ${script} NAME_WE)
    add_test(NAME ${prefix}_${name} COMMAND node --test --test-reporter=spec ${script})
    set_tests_properties(${prefix}_${name} PROPERTIES TIMEOUT 600 ENVIRONMENT
      "LAPMESH_BINARY=$<TARGET_FILE:lapmesh>;${LAPMESH_TEST_ENVIRONMENT}${extra_env}")
  endforeach()
endfunction()

# HTTP API tests.
lapmesh_node_tests(server server "")
# Browser tests: playwright-core drives Debian's chromium (headless, SwiftShader) on the page;
# screenshots of each state go to <build>/web-test-output/.
lapmesh_node_tests(web web ";LAPMESH_WEB_TEST_OUTPUT=${CMAKE_BINARY_DIR}/web-test-output")

# Another CMake project builds against the installed lapmesh::core (find_package(lapmesh)).
set(LAPMESH_CONSUMER_FLAGS "")
if(LAPMESH_SANITIZE)
  set(LAPMESH_CONSUMER_FLAGS "-DCMAKE_CXX_FLAGS=-fsanitize=address,undefined"
                             "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined")
endif()
add_test(NAME install_consumer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.sh ${CMAKE_BINARY_DIR}
                 -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} ${LAPMESH_CONSUMER_FLAGS})
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)

# The documents against the repository (scripts/check_docs.mjs): docs/architecture.md names every
# folder and only folders that exist, every relative link resolves, README.md links every doc.
add_test(NAME docs_check COMMAND node ${CMAKE_SOURCE_DIR}/scripts/check_docs.mjs)
set_tests_properties(docs_check PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
