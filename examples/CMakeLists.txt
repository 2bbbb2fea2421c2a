# Examples are built against the generated single header alone (single_include/), as a user
# who drops prodeb.hpp into an application would.
file(GLOB PRODEB_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM PRODEB_EXAMPLE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/model_instances.cpp)  # part of the embedding example
foreach(src ${PRODEB_EXAMPLE_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(example_${name} ${src})
  target_include_directories(example_${name} PRIVATE ${PROJECT_SOURCE_DIR}/single_include)
  target_include_directories(example_${name} SYSTEM PRIVATE ${PRODEB_XSIMD_INCLUDE_DIR})
  target_link_libraries(example_${name} PRIVATE Threads::Threads prodeb_build_flags)
endforeach()
# The embedding example links the shipped model's bytes (scripts/embed_model.py).
set(_embedded ${CMAKE_CURRENT_BINARY_DIR}/generated/default_model.cpp)
set(_embed_deps ${PROJECT_SOURCE_DIR}/scripts/embed_model.py)
if(EXISTS ${PROJECT_SOURCE_DIR}/models/prodebnet_default.pdnm)
  list(APPEND _embed_deps ${PROJECT_SOURCE_DIR}/models/prodebnet_default.pdnm)
endif()
add_custom_command(OUTPUT ${_embedded}
  COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/embed_model.py ${PROJECT_SOURCE_DIR}/models/prodebnet_default.pdnm
          ${_embedded} prodeb_default_model
  DEPENDS ${_embed_deps})
# Its network code is compiled once, in model_instances.cpp, and declared extern in embed_inference.cpp
# (the pattern of docs/embedded.md, "Compile time").
target_sources(example_embed_inference PRIVATE ${_embedded} model_instances.cpp)
target_compile_definitions(example_embed_inference PRIVATE PRODEB_MODEL_INSTANCES_ELSEWHERE)
# The same example in the embedded configuration (docs/embedded.md): no threads, one model width.
add_executable(example_embed_inference_minimal embed_inference.cpp model_instances.cpp ${_embedded})
target_include_directories(example_embed_inference_minimal PRIVATE ${PROJECT_SOURCE_DIR}/single_include)
target_include_directories(example_embed_inference_minimal SYSTEM PRIVATE ${PRODEB_XSIMD_INCLUDE_DIR})
target_compile_definitions(example_embed_inference_minimal PRIVATE PRODEB_NO_THREADS PRODEB_MODEL_WIDTH=16 PRODEB_MODEL_INSTANCES_ELSEWHERE)
target_link_libraries(example_embed_inference_minimal PRIVATE prodeb_build_flags)

# The examples that run in a moment are also tests (they check their own results).
if(PRODEB_BUILD_TESTS)
  foreach(name embed_inference embed_inference_minimal readme_usage own_pixels)
    add_test(NAME example_${name} COMMAND example_${name})
  endforeach()
  # The README's one-line compile against the single header, run as written (g++ of this machine).
  if(NOT CMAKE_CROSSCOMPILING)
    add_test(NAME example_readme_compile COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/readme_compile
      -P ${CMAKE_CURRENT_SOURCE_DIR}/readme_compile.cmake)
  endif()
endif()

# The OpenCV example (interop/opencv.hpp is not in the single headers: it uses include/); its test
# is in tests/CMakeLists.txt (it needs a video written first).
if(PRODEB_HAVE_OPENCV)
  add_executable(example_opencv_video opencv/compensate_video.cpp)
  target_link_libraries(example_opencv_video PRIVATE prodeb::prodeb prodeb_build_flags opencv_core opencv_videoio)
  target_include_directories(example_opencv_video SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
