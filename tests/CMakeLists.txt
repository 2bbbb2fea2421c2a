find_package(doctest CONFIG REQUIRED)

# Main suite: every tests/test_*.cpp plus two translation units that include every header.
file(GLOB PRODEB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(prodeb_tests main.cpp every_header_a.cpp every_header_b.cpp ${PRODEB_TEST_SOURCES})
target_link_libraries(prodeb_tests PRIVATE prodeb::prodeb prodeb_build_flags doctest::doctest)
target_compile_definitions(prodeb_tests PRIVATE PRODEB_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  PRODEB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_test(NAME unit COMMAND prodeb_tests)
