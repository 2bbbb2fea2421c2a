# SPDX-License-Identifier: MIT
# The shipped default model is embedded into the tool (see scripts/embed_model.py).
set(PRODEB_DEFAULT_MODEL ${PROJECT_SOURCE_DIR}/models/prodebnet_default.pdnm)
set(PRODEB_EMBEDDED_MODEL_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/default_model.cpp)
set(_embed_deps ${PROJECT_SOURCE_DIR}/scripts/embed_model.py)
if(EXISTS ${PRODEB_DEFAULT_MODEL})
  list(APPEND _embed_deps ${PRODEB_DEFAULT_MODEL})
endif()
add_custom_command(OUTPUT ${PRODEB_EMBEDDED_MODEL_CPP}
  COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/embed_model.py ${PRODEB_DEFAULT_MODEL}
          ${PRODEB_EMBEDDED_MODEL_CPP} prodeb_default_model
  DEPENDS ${_embed_deps}
  COMMENT "Embedding the default ProDebNet model")
# Re-configure when a model appears or disappears.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/models)

# The sample image and depth map of `prodeb demo` (examples/data/), embedded the same way, so that
# an installed tool needs no data files.
set(PRODEB_EMBEDDED_SAMPLE_CPPS)
foreach(_sample image depth colour)
  set(_src ${PROJECT_SOURCE_DIR}/examples/data/sample_${_sample}.png)
  set(_out ${CMAKE_CURRENT_BINARY_DIR}/generated/sample_${_sample}.cpp)
  add_custom_command(OUTPUT ${_out}
    COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/embed_model.py ${_src} ${_out} prodeb_sample_${_sample}
    DEPENDS ${PROJECT_SOURCE_DIR}/scripts/embed_model.py ${_src}
    COMMENT "Embedding the demo's sample ${_sample}")
  list(APPEND PRODEB_EMBEDDED_SAMPLE_CPPS ${_out})
endforeach()

# Not a unity build: the commands compiled one by one take no more CPU than two unity batches
# (gcc -O2: 291 s against about 300 s) and spread evenly over the cores, the longest (train,
# 71 s) first, so that it does not finish alone (scripts/setup.sh builds only this target).
#
# PRODEB_CLI_COMMANDS picks the subcommands compiled in (each cmd_<name>.cpp registers itself, so
# one left out is simply absent from the tool): "all", or a list such as
# "compensate;project;selfcheck" for a small embedded tool (and for the aarch64 test build, which
# runs only those under qemu). The tests of commands left out are registered but disabled.
set(PRODEB_CLI_COMMANDS all CACHE STRING "prodeb subcommands to build: all, or a list (compensate;project;...)")
file(GLOB _command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
set(PRODEB_CLI_ALL_COMMANDS)
foreach(_src ${_command_sources})
  get_filename_component(_name ${_src} NAME_WE)
  string(REGEX REPLACE "^cmd_" "" _name ${_name})
  list(APPEND PRODEB_CLI_ALL_COMMANDS ${_name})
endforeach()
if(PRODEB_CLI_COMMANDS STREQUAL "all")
  set(PRODEB_CLI_BUILT_COMMANDS ${PRODEB_CLI_ALL_COMMANDS})
else()
  string(REPLACE "," ";" PRODEB_CLI_BUILT_COMMANDS "${PRODEB_CLI_COMMANDS}")
  foreach(_name ${PRODEB_CLI_BUILT_COMMANDS})
    if(NOT _name IN_LIST PRODEB_CLI_ALL_COMMANDS)
      string(REPLACE ";" ", " _known "${PRODEB_CLI_ALL_COMMANDS}")
      message(FATAL_ERROR "PRODEB_CLI_COMMANDS: no command '${_name}' (the commands: all, or a list of ${_known})")
    endif()
  endforeach()
endif()
set(PRODEB_TOOL_SOURCES)
foreach(_name train ${PRODEB_CLI_BUILT_COMMANDS})  # train first when built (see above)
  if(_name IN_LIST PRODEB_CLI_BUILT_COMMANDS)
    list(APPEND PRODEB_TOOL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cmd_${_name}.cpp)
  endif()
endforeach()
list(REMOVE_DUPLICATES PRODEB_TOOL_SOURCES)
add_executable(prodeb_cli ${PRODEB_TOOL_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp ${PRODEB_EMBEDDED_MODEL_CPP} ${PRODEB_EMBEDDED_SAMPLE_CPPS})
# The network code behind prodebnet::Model and the kernels are compiled once (model_instances.cpp,
# shared with the test programs), not in every command that loads a model (about 20 s of gcc -O2 each).
prodeb_model_instances(prodeb_cli)
set_target_properties(prodeb_cli PROPERTIES OUTPUT_NAME prodeb)
target_link_libraries(prodeb_cli PRIVATE prodeb::prodeb prodeb_build_flags)
# The installed tool finds <prefix>/share/prodeb from its own location (tools/installed_data.hpp).
target_compile_definitions(prodeb_cli PRIVATE PRODEB_DATADIR_RELATIVE="${CMAKE_INSTALL_DATADIR}/prodeb")
install(TARGETS prodeb_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The build tree mirrors that layout for the shipped models (<build>/share/prodeb/), so that the
# tool in the build tree finds them by name (--model prodebnet_default) as the installed one does.
foreach(_model ${PRODEB_SHIPPED_MODELS})
  get_filename_component(_model_name ${_model} NAME)
  configure_file(${_model} ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/prodeb/${_model_name} COPYONLY)
endforeach()
# Data-parallel training under mpirun: the tool links MPI; without a launcher it runs as
# one process, as any other build.
if(PRODEB_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_link_libraries(prodeb_cli PRIVATE MPI::MPI_CXX)
  target_compile_definitions(prodeb_cli PRIVATE PRODEB_WITH_MPI=1)
endif()

# The tool as the script-driven tests run it: directly, or through the emulator in a cross build
# (ctest adds CMAKE_CROSSCOMPILING_EMULATOR only to tests whose command is the target itself).
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  set(_emulator)
  foreach(_word IN LISTS CMAKE_CROSSCOMPILING_EMULATOR)
    string(APPEND _emulator "'${_word}' ")
  endforeach()
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/prodeb-run-$<CONFIG> CONTENT "#!/bin/sh\nexec ${_emulator}'$<TARGET_FILE:prodeb_cli>' \"$@\"\n"
    FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  set(PRODEB_CLI_RUN ${CMAKE_CURRENT_BINARY_DIR}/prodeb-run-$<CONFIG>)
else()
  set(PRODEB_CLI_RUN $<TARGET_FILE:prodeb_cli>)
endif()

# The tool's tests (tests/cli/): they see this directory's variables (PRODEB_CLI_RUN, the commands built).
if(PRODEB_BUILD_TESTS)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/cli ${PROJECT_BINARY_DIR}/tests/cli)
endif()
