cmake_minimum_required(VERSION 3.20)
project(prodeb VERSION 0.1.0 LANGUAGES CXX)

# ---- options -------------------------------------------------------------------------------
option(PRODEB_USE_SINGLE_HEADER "prodeb::prodeb uses single_include/ instead of include/" OFF)
option(PRODEB_BUILD_TESTS "Build the test suite" ON)
option(PRODEB_BUILD_TOOLS "Build the prodeb command-line tool" ON)
option(PRODEB_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(PRODEB_BUILD_EXAMPLES "Build the examples" ON)
option(PRODEB_WERROR "Treat warnings as errors in prodeb's own targets" OFF)
option(PRODEB_SANITIZE "Build with AddressSanitizer + UBSan" OFF)
option(PRODEB_FORCE_SCALAR "Use the scalar fallback instead of xsimd" OFF)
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

# ---- own targets ----------------------------------------------------------------------------
if(PRODEB_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(PRODEB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PRODEB_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(PRODEB_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
