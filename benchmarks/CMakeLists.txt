# Each benchmarks/bench_*.cpp is its own executable.
find_package(benchmark QUIET)
file(GLOB PRODEB_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${PRODEB_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE prodeb::prodeb prodeb_build_flags)
endforeach()
