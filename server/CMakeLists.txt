file(GLOB LAPMESH_SERVER_SOURCES CONFIGURE_DEPENDS *.cpp)
list(REMOVE_ITEM LAPMESH_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
# Everything but main() is a library, so tests can drive the server code in-process too.
add_library(lapmesh_server STATIC ${LAPMESH_SERVER_SOURCES})
target_include_directories(lapmesh_server PUBLIC ${CMAKE_SOURCE_DIR} SYSTEM PUBLIC ${HTTPLIB_INCLUDE_DIR})
target_link_libraries(lapmesh_server PUBLIC lapmesh_core nlohmann_json::nlohmann_json
                      ${HTTPLIB_LIBRARY} Threads::Threads)
target_compile_definitions(lapmesh_server PUBLIC LAPMESH_VERSION="${PROJECT_VERSION}")

add_executable(lapmesh main.cpp)
target_link_libraries(lapmesh PRIVATE lapmesh_server)
