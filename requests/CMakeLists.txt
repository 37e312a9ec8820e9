# lapmesh_requests: the requests both front ends serve (spectrum, filter, ROI, edit), each parsed in
# one step from a JSON body or command-line options and applied to core, and the JSON shapes both
# print (the mesh report, printable messages). No HTTP, no CLI.
add_library(lapmesh_requests STATIC fields.cpp json_encode.cpp requests.cpp)
# The version both front ends print, from project(VERSION) as the package config's is.
configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/requests/version.h @ONLY)
target_include_directories(lapmesh_requests PUBLIC ${CMAKE_SOURCE_DIR}
                                                   ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(lapmesh_requests PUBLIC lapmesh::core nlohmann_json::nlohmann_json)
