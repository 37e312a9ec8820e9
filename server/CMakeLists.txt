# lapmesh_server: the HTTP service (routes, service, store, cache, jobs, metrics); `lapmesh serve`
# (cli/) calls server::run.
# net/: the transport (poller, worker threads); http/: the API on it (routes, hooks, encoders).
file(GLOB LAPMESH_SERVER_SOURCES CONFIGURE_DEPENDS *.cpp net/*.cpp http/*.cpp)
# The API description is compiled in, so a binary always serves the spec it implements.
file(READ ${CMAKE_SOURCE_DIR}/proto/openapi.yaml LAPMESH_OPENAPI_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/proto/openapi.yaml)
configure_file(openapi_spec.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi_spec.cpp @ONLY)
find_package(OpenSSL REQUIRED)  # SHA-256 for content ids; cpp-httplib's package depends on it
# A library, so tests can drive the server code in-process too.
add_library(lapmesh_server STATIC ${LAPMESH_SERVER_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/openapi_spec.cpp)
target_include_directories(lapmesh_server PUBLIC ${CMAKE_SOURCE_DIR} SYSTEM PRIVATE ${HTTPLIB_INCLUDE_DIR})
target_link_libraries(lapmesh_server PUBLIC lapmesh_requests Threads::Threads
                      PRIVATE ${HTTPLIB_LIBRARY} OpenSSL::Crypto)
