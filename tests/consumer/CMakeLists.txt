# A downstream project: finds an installed prodeb with find_package(prodeb CONFIG).
cmake_minimum_required(VERSION 3.20)
project(prodeb_consumer LANGUAGES CXX)
find_package(prodeb CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE prodeb::prodeb)
