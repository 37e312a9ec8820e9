# lapmesh::core: the numerics and mesh I/O. Public headers live under include/lapmesh/; src/
# holds the sources and the internal headers (BLAS split, Cholesky solves, format readers).
file(GLOB_RECURSE LAPMESH_CORE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
find_package(BLAS REQUIRED)
add_library(lapmesh_core STATIC ${LAPMESH_CORE_SOURCES})
add_library(lapmesh::core ALIAS lapmesh_core)
set_target_properties(lapmesh_core PROPERTIES EXPORT_NAME core)
target_include_directories(lapmesh_core
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# SuiteSparse 5 ships no CMake package: CHOLMOD and SuiteSparse_config (whose allocator hooks
# tune_process sets) by path.
target_include_directories(lapmesh_core SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})
# Eigen's own OpenMP split of its dense products chooses its blocking, and so its sums, by the
# thread count: off, so that every result is the same bits on any number of threads
# (docs/eigenbasis.md, "Determinism"). Public, so that every translation unit instantiates
# Eigen's products alike. The products that pay for threads are lapmesh's own (spectrum/blas.h,
# filters.cpp), cut into parts fixed by their shapes.
target_compile_definitions(lapmesh_core PUBLIC EIGEN_DONT_PARALLELIZE)
target_link_libraries(lapmesh_core
  PUBLIC Eigen3::Eigen
  PRIVATE OpenMP::OpenMP_CXX Spectra::Spectra ${CHOLMOD_LIBRARY} ${SUITESPARSE_CONFIG_LIBRARY}
          BLAS::BLAS TinyGLTF::TinyGLTF draco::draco Threads::Threads ${CMAKE_DL_LIBS})
