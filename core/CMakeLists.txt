file(GLOB LAPMESH_CORE_SOURCES CONFIGURE_DEPENDS *.cpp io/*.cpp)
find_package(BLAS REQUIRED)
add_library(lapmesh_core STATIC ${LAPMESH_CORE_SOURCES})
target_include_directories(lapmesh_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lapmesh_core
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE Spectra::Spectra cholmod_external BLAS::BLAS TinyGLTF::TinyGLTF draco::draco Threads::Threads)
