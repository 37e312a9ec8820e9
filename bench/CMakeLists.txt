find_package(benchmark REQUIRED)
file(GLOB LAPMESH_BENCH_SOURCES CONFIGURE_DEPENDS bench_*.cpp)
foreach(source ${LAPMESH_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  # lapmesh_cli for cli::checkout_root (bench_data.h: the test meshes are found at run time)
  target_link_libraries(${name} PRIVATE lapmesh::core lapmesh_cli benchmark::benchmark)
endforeach()
# bench_cholesky_solve times core's own SparseCholesky and bench_narrow_gemm its products (private
# headers); bench_read times the file's read as read_mesh_file does it (io/formats_internal.h).
target_include_directories(bench_cholesky_solve PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
target_include_directories(bench_narrow_gemm PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
target_include_directories(bench_read PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
