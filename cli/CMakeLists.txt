# The command line: argument parsing (a library, so the request tests can parse options too) and
# the lapmesh executable, one file per subcommand; `lapmesh serve` calls server::run.
add_library(lapmesh_cli STATIC cli.cpp)
target_include_directories(lapmesh_cli PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lapmesh_cli PUBLIC lapmesh_requests)

file(GLOB LAPMESH_COMMANDS CONFIGURE_DEPENDS cmd_*.cpp)
add_executable(lapmesh main.cpp ${LAPMESH_COMMANDS})
target_link_libraries(lapmesh PRIVATE lapmesh_cli lapmesh_server nlohmann_json::nlohmann_json)
