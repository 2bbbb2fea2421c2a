cmake_minimum_required(VERSION 3.20)
project(prodeb VERSION 0.1.0 LANGUAGES CXX)

# ---- options -------------------------------------------------------------------------------
option(PRODEB_USE_SINGLE_HEADER "prodeb::prodeb uses single_include/ instead of include/" OFF)
option(PRODEB_BUILD_TESTS "Build the test suite" ON)
option(PRODEB_BUILD_TOOLS "Build the prodeb command-line tool" ON)
option(PRODEB_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(PRODEB_BENCHMARKS_IN_ALL "Benchmarks are part of the default build target (OFF: configured, built only on request)" ON)
option(PRODEB_BUILD_EXAMPLES "Build the examples" ON)
option(PRODEB_WERROR "Treat warnings as errors in prodeb's own targets" OFF)
option(PRODEB_SANITIZE "Build with AddressSanitizer + UBSan" OFF)
option(PRODEB_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(PRODEB_BUILD_EXTRA_TESTS "Also build and register the core-only and concurrency test executables" OFF)
option(PRODEB_FORCE_SCALAR "Use the scalar fallback instead of xsimd" OFF)
option(PRODEB_UNITY_BUILD "Build the test suites and the CLI as unity builds (a few translation units each)" ON)
set(PRODEB_MARCH "native" CACHE STRING "-march= value for prodeb's own targets (empty: compiler default)")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

find_package(Threads REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)  # generated sources (embedded model)
# xsimd is header-only. Debian's xsimd package config links a non-existent "xtl" target, so
# prodeb only locates the headers (the same lookup runs in the installed package config).
find_path(PRODEB_XSIMD_INCLUDE_DIR xsimd/xsimd.hpp REQUIRED)

# ---- the library: header-only INTERFACE target ---------------------------------------------
add_library(prodeb INTERFACE)
add_library(prodeb::prodeb ALIAS prodeb)
if(PRODEB_USE_SINGLE_HEADER)
  set(_prodeb_inc ${CMAKE_CURRENT_SOURCE_DIR}/single_include)
else()
  set(_prodeb_inc ${CMAKE_CURRENT_SOURCE_DIR}/include)
endif()
target_include_directories(prodeb INTERFACE $<BUILD_INTERFACE:${_prodeb_inc}> $<INSTALL_INTERFACE:include>)
target_compile_features(prodeb INTERFACE cxx_std_20)
target_include_directories(prodeb SYSTEM INTERFACE $<BUILD_INTERFACE:${PRODEB_XSIMD_INCLUDE_DIR}>)
target_link_libraries(prodeb INTERFACE Threads::Threads)

# Flags for prodeb's own executables (tests, tools, benchmarks, examples).
add_library(prodeb_build_flags INTERFACE)
target_compile_options(prodeb_build_flags INTERFACE -Wall -Wextra -Wpedantic)
if(PRODEB_WERROR)
  target_compile_options(prodeb_build_flags INTERFACE -Werror)
endif()
if(PRODEB_MARCH)
  target_compile_options(prodeb_build_flags INTERFACE -march=${PRODEB_MARCH})
endif()
if(PRODEB_FORCE_SCALAR)
  target_compile_definitions(prodeb_build_flags INTERFACE PRODEB_FORCE_SCALAR=1)
endif()
if(PRODEB_SANITIZE)
  target_compile_options(prodeb_build_flags INTERFACE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(prodeb_build_flags INTERFACE -fsanitize=address,undefined)
endif()
if(PRODEB_SANITIZE_THREAD)
  target_compile_options(prodeb_build_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(prodeb_build_flags INTERFACE -fsanitize=thread)
endif()

# Unity builds of prodeb's multi-file targets. The library is header-only, so every translation
# unit compiles (and optimises) the inline code it uses again; grouping a target's files into
# one batch per core compiles most of it once, which halves the build of the suites. (Two batches
# per core were tried for the test suites: the clang ASan build got slower — the network tests
# instantiate the same networks in more translation units — so BATCHES_PER_CORE stays 1 there.) Files are
# dealt to the batches in turn (sorted names, so the heavy network suites spread over all of
# them); files marked SKIP_UNITY_BUILD_INCLUSION (doctest's main, the every-header checks) stay alone.
cmake_host_system_information(RESULT _prodeb_cores QUERY NUMBER_OF_LOGICAL_CORES)
function(prodeb_unity_build target)
  # prodeb_unity_build(TARGET [BATCHES_PER_CORE N]): N batches per core (default 1).
  cmake_parse_arguments(PARSE_ARGV 1 _u "" "BATCHES_PER_CORE" "")
  if(NOT _u_BATCHES_PER_CORE)
    set(_u_BATCHES_PER_CORE 1)
  endif()
  if(NOT PRODEB_UNITY_BUILD)
    return()
  endif()
  get_target_property(_sources ${target} SOURCES)
  set(_alone)
  set(_batched)
  foreach(_src ${_sources})
    get_source_file_property(_skip ${_src} SKIP_UNITY_BUILD_INCLUSION)
    if(_skip)
      list(APPEND _alone ${_src})
    else()
      list(APPEND _batched ${_src})
    endif()
  endforeach()
  list(LENGTH _batched _n)
  set(_batches ${_prodeb_cores})
  if(_batches LESS 2)
    set(_batches 2)
  endif()
  if(_n EQUAL 0)
    return()
  endif()
  math(EXPR _batches "${_batches} * ${_u_BATCHES_PER_CORE}")
  math(EXPR _size "(${_n} + ${_batches} - 1) / ${_batches}")
  math(EXPR _batches "(${_n} + ${_size} - 1) / ${_size}")
  # Batch b takes files b, b + batches, ...: reorder so that consecutive runs are those sets.
  set(_dealt)
  math(EXPR _last_batch "${_batches} - 1")
  math(EXPR _last_file "${_n} - 1")
  foreach(_b RANGE ${_last_batch})
    foreach(_i RANGE ${_b} ${_last_file} ${_batches})
      list(GET _batched ${_i} _src)
      list(APPEND _dealt ${_src})
    endforeach()
  endforeach()
  set_target_properties(${target} PROPERTIES SOURCES "${_alone};${_dealt}" UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${_size})
endfunction()

# ---- install + package config ---------------------------------------------------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS prodeb EXPORT prodebTargets)
install(DIRECTORY ${_prodeb_inc}/prodeb DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT prodebTargets NAMESPACE prodeb:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/prodeb)
configure_package_config_file(cmake/prodebConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/prodebConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/prodeb)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/prodebConfigVersion.cmake COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/prodebConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/prodebConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/prodeb)
# pkg-config (arch-independent, like the headers): `pkg-config --cflags --libs prodeb` (compile with -std=c++20).
configure_file(cmake/prodeb.pc.in ${CMAKE_CURRENT_BINARY_DIR}/prodeb.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/prodeb.pc DESTINATION ${CMAKE_INSTALL_DATADIR}/pkgconfig)
# The shipped models, under <prefix>/share/prodeb/ (the installed tool also finds them by name: --model NAME).
file(GLOB PRODEB_SHIPPED_MODELS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/models/*.pdnm)
install(FILES ${PRODEB_SHIPPED_MODELS} DESTINATION ${CMAKE_INSTALL_DATADIR}/prodeb)

# ---- own targets ----------------------------------------------------------------------------
if(PRODEB_BUILD_TESTS)
  enable_testing()  # before tools/, which registers the CLI's smoke tests
endif()
if(PRODEB_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(PRODEB_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(PRODEB_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(PRODEB_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

include(cmake/packaging.cmake)
