find_package(doctest CONFIG REQUIRED)

# Main suite: every tests/test_*.cpp plus two translation units that include every header.
file(GLOB PRODEB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(prodeb_tests main.cpp every_header_a.cpp every_header_b.cpp ${PRODEB_TEST_SOURCES})
target_link_libraries(prodeb_tests PRIVATE prodeb::prodeb prodeb_build_flags doctest::doctest)
target_compile_definitions(prodeb_tests PRIVATE PRODEB_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  PRODEB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_test(NAME unit COMMAND prodeb_tests)

# The same tests against the generated single header alone (no include/ on the path).
set(PRODEB_SINGLE_HEADER_TESTS test_tensor.cpp test_nn_kernels.cpp test_nn_layers.cpp)
add_executable(prodeb_tests_single main.cpp ${PRODEB_SINGLE_HEADER_TESTS})
target_include_directories(prodeb_tests_single PRIVATE ${PROJECT_SOURCE_DIR}/single_include)
target_include_directories(prodeb_tests_single SYSTEM PRIVATE ${PRODEB_XSIMD_INCLUDE_DIR})
target_link_libraries(prodeb_tests_single PRIVATE Threads::Threads prodeb_build_flags doctest::doctest)
add_test(NAME unit_single_header COMMAND prodeb_tests_single)

# A channel mismatch in a composed network is a compile error with a readable message.
add_executable(compile_fail_channel_mismatch EXCLUDE_FROM_ALL compile_fail/channel_mismatch.cpp)
target_link_libraries(compile_fail_channel_mismatch PRIVATE prodeb::prodeb prodeb_build_flags)
add_executable(compile_ok_channel_control EXCLUDE_FROM_ALL compile_fail/channel_mismatch.cpp)
target_compile_definitions(compile_ok_channel_control PRIVATE PRODEB_EXPECT_OK=1)
target_link_libraries(compile_ok_channel_control PRIVATE prodeb::prodeb prodeb_build_flags)
add_test(NAME compile_fail_channel_mismatch
  COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target compile_fail_channel_mismatch)
set_tests_properties(compile_fail_channel_mismatch PROPERTIES
  PASS_REGULAR_EXPRESSION "prodeb: channel mismatch in a composed network")
add_test(NAME compile_ok_channel_control
  COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target compile_ok_channel_control)

# find_package(prodeb CONFIG) works for a downstream project after install.
add_test(NAME install_and_consume COMMAND ${CMAKE_COMMAND}
  -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DWORK_DIR=${CMAKE_BINARY_DIR}/install_consumer_test -DCXX=${CMAKE_CXX_COMPILER}
  -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)

# The core suites alone (tensors, kernels, layers, metrics): cheap to build in extra
# configurations such as the scalar fallback.
add_executable(prodeb_tests_core EXCLUDE_FROM_ALL main.cpp test_tensor.cpp test_nn_kernels.cpp test_nn_layers.cpp test_metrics.cpp)
target_link_libraries(prodeb_tests_core PRIVATE prodeb::prodeb prodeb_build_flags doctest::doctest)
target_compile_definitions(prodeb_tests_core PRIVATE PRODEB_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  PRODEB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_test(NAME unit_core COMMAND prodeb_tests_core)
