# A project outside lapmesh that uses the installed core, as an embedding program would.
cmake_minimum_required(VERSION 3.20)
project(lapmesh_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(lapmesh 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE lapmesh::core)
