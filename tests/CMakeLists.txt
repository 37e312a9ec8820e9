find_package(GTest REQUIRED)
include(GoogleTest)

add_library(lapmesh_test_support INTERFACE)
target_include_directories(lapmesh_test_support INTERFACE ${CMAKE_SOURCE_DIR})
target_compile_definitions(lapmesh_test_support INTERFACE
  LAPMESH_TEST_DATA_DIR="${LAPMESH_TEST_DATA_DIR}"
  LAPMESH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  LAPMESH_BINARY="$<TARGET_FILE:lapmesh>")
target_link_libraries(lapmesh_test_support INTERFACE lapmesh_server GTest::gtest_main)

# One executable per tests/test_*.cpp; every TEST becomes its own CTest entry.
file(GLOB LAPMESH_TEST_SOURCES CONFIGURE_DEPENDS test_*.cpp)
foreach(source ${LAPMESH_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE lapmesh_test_support)
  add_dependencies(${name} lapmesh)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()

# Node's test runner on the real `lapmesh serve` binary: one CTest entry PREFIX_NAME per
# FOLDER/NAME.test.mjs, with the paths the tests read in the environment (plus EXTRA_ENV).
function(lapmesh_node_tests prefix folder extra_env)
  file(GLOB scripts CONFIGURE_DEPENDS ${folder}/*.test.mjs)
  foreach(script ${scripts})
    get_filename_component(name ${script} NAME_WE)
    add_test(NAME ${prefix}_${name} COMMAND node --test --test-reporter=spec ${script})
    set_tests_properties(${prefix}_${name} PROPERTIES TIMEOUT 600 ENVIRONMENT
      "LAPMESH_BINARY=$<TARGET_FILE:lapmesh>;LAPMESH_SOURCE_DIR=${CMAKE_SOURCE_DIR};LAPMESH_TEST_DATA_DIR=${LAPMESH_TEST_DATA_DIR}${extra_env}")
  endforeach()
endfunction()

# HTTP API tests.
lapmesh_node_tests(server server "")
# Browser tests: playwright-core drives Debian's chromium (headless, SwiftShader) on the page;
# screenshots of each state go to <build>/web-test-output/.
lapmesh_node_tests(web web ";LAPMESH_WEB_TEST_OUTPUT=${CMAKE_BINARY_DIR}/web-test-output")
