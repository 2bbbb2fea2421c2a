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
# Data-parallel training under mpirun (issue 13): the tool links MPI; without a launcher it runs as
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

# Smoke tests of the tool itself (the library is tested by tests/): the main job, the built-in
# checks, and the error contract (a missing file is named, exit code 1; a usage error is 2).
if(PRODEB_BUILD_TESTS)
  add_test(NAME cli_version COMMAND prodeb_cli --version)
  set_tests_properties(cli_version PROPERTIES PASS_REGULAR_EXPRESSION "^prodeb ${PROJECT_VERSION}\ninstruction set: [^\n]+\nmodel format: version [0-9]+")
  add_test(NAME cli_selfcheck COMMAND prodeb_cli selfcheck --size 64)
  add_test(NAME cli_demo COMMAND prodeb_cli demo --out ${CMAKE_CURRENT_BINARY_DIR}/cli_demo)
  add_test(NAME cli_missing_file COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=1
    "-DEXPECT_TEXT=missing-target.png': cannot open"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake compensate --target missing-target.png --observed missing-observed.png --out unused.png)
  add_test(NAME cli_usage_error COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=2
    "-DEXPECT_TEXT=unknown option"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake compensate --no-such-option 1)
  # Blur families (issue 10): project and eval take --blur; bad names and stray parameters are usage errors.
  set(_sample ${PROJECT_SOURCE_DIR}/examples/data)
  add_test(NAME cli_project_blur COMMAND prodeb_cli project --image ${_sample}/sample_image.png --depth ${_sample}/sample_depth.png
    --blur anisotropic --blur-aspect 0.3 --blur-angle 60 --out ${CMAKE_CURRENT_BINARY_DIR}/cli_project_blur.pfm)
  set_tests_properties(cli_project_blur PROPERTIES PASS_REGULAR_EXPRESSION "blur anisotropic")
  add_test(NAME cli_eval_blur COMMAND prodeb_cli eval --images ${_sample} --depths procedural --crop 32 --methods none,zhang-nayar
    --blur gauss,pillbox,mixture --pillbox-share 0.7 --threads-list 1 --repeats 1 --no-calibration)
  set_tests_properties(cli_eval_blur PROPERTIES PASS_REGULAR_EXPRESSION "### blur: pillbox.*### blur: mixture")
  add_test(NAME cli_blur_unknown COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=2
    "-DEXPECT_TEXT=unknown blur family 'disc'"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake project --image x.png --depth d.png --blur disc --out y.png)
  add_test(NAME cli_blur_stray_parameter COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=2
    "-DEXPECT_TEXT=--blur-aspect goes with --blur anisotropic"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake project --image x.png --depth d.png --blur pillbox --blur-aspect 0.3 --out y.png)
  # Network + refinement: Zhang-Nayar warm-started from the network's P (needs the scene; refused without --refine).
  add_test(NAME cli_compensate_refine COMMAND prodeb_cli compensate --target ${_sample}/sample_image.png --observed ${_sample}/sample_image.png
    --refine 3 --depth ${_sample}/sample_depth.png --out ${CMAKE_CURRENT_BINARY_DIR}/cli_compensate_refine.pfm)
  set_tests_properties(cli_compensate_refine PROPERTIES PASS_REGULAR_EXPRESSION "\\+ 3 Zhang-Nayar iterations")
  add_test(NAME cli_compensate_scene_needs_refine COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=2
    "-DEXPECT_TEXT=--depth goes with --refine N"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake compensate --target x.png --observed y.png --depth d.png --out p.png)
  # --precision: auto runs everywhere (int8 where the CPU has VNNI, else fp32) and says which; unknown names are usage errors.
  add_test(NAME cli_compensate_precision COMMAND prodeb_cli compensate --target ${_sample}/sample_image.png --observed ${_sample}/sample_image.png
    --precision auto --out ${CMAKE_CURRENT_BINARY_DIR}/cli_compensate_precision.pfm)
  set_tests_properties(cli_compensate_precision PROPERTIES PASS_REGULAR_EXPRESSION "(int8|fp32) in [0-9.]+ ms")
  add_test(NAME cli_eval_precision_list COMMAND prodeb_cli eval --images ${_sample} --depths procedural --crop 32 --methods prodebnet
    --precision-list fp32,auto --threads-list 1 --repeats 1 --no-calibration)
  set_tests_properties(cli_eval_precision_list PROPERTIES PASS_REGULAR_EXPRESSION "prodebnet-C16-fp32 \\(built-in\\)")
  add_test(NAME cli_precision_unknown COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=2
    "-DEXPECT_TEXT=option --precision: unknown precision 'bf17' (expected fp32, int8 or auto)"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake compensate --target x.png --observed y.png --precision bf17 --out p.png)
  # quantise: an int8 calibration added to the built-in model (format version 3), then used by compensate.
  add_test(NAME cli_quantise COMMAND prodeb_cli quantise --images ${_sample} --depths ${_sample} --scenes 2 --crop 32
    --out ${CMAKE_CURRENT_BINARY_DIR}/cli_quantise.pdnm)
  set_tests_properties(cli_quantise PROPERTIES PASS_REGULAR_EXPRESSION "18 int8 layers calibrated on 2 training scenes" FIXTURES_SETUP quantised_model)
  add_test(NAME cli_quantise_compensate COMMAND prodeb_cli compensate --model ${CMAKE_CURRENT_BINARY_DIR}/cli_quantise.pdnm
    --target ${_sample}/sample_image.png --observed ${_sample}/sample_image.png --precision auto --out ${CMAKE_CURRENT_BINARY_DIR}/cli_quantise_p.pfm)
  set_tests_properties(cli_quantise_compensate PROPERTIES PASS_REGULAR_EXPRESSION "(int8|fp32) in [0-9.]+ ms" FIXTURES_REQUIRED quantised_model)
  add_test(NAME cli_quantise_bad_out COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=2
    "-DEXPECT_TEXT=must end in .pdnm"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake quantise --images x --depths y --out m.bin)
  # --stop-after + --resume: the same model, byte for byte, as one uninterrupted run.
  add_test(NAME cli_train_stop_resume COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DDATA=${_sample}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_train_stop_resume -P ${CMAKE_CURRENT_SOURCE_DIR}/train_stop_resume.cmake)
  # Colour (issue 11): colour in, colour out, in every image command; the colour options' errors.
  add_test(NAME cli_colour COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DDATA=${_sample}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_colour -P ${CMAKE_CURRENT_SOURCE_DIR}/colour_cli.cmake)
  # The frame stream (issue 11): folder and raw modes, a short stdin, SIGKILL mid-stream.
  add_test(NAME cli_stream COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stream_cli.sh ${PRODEB_CLI_RUN} ${PROJECT_SOURCE_DIR}
    ${CMAKE_CURRENT_BINARY_DIR}/cli_stream)
  # A cross build's results against the host build's (PRODEB_REFERENCE_CLI: that build's tool).
  if(PRODEB_REFERENCE_CLI)
    add_test(NAME cli_matches_reference COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/compare_builds.sh ${PRODEB_REFERENCE_CLI} ${PRODEB_CLI_RUN}
      ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_matches_reference)
  endif()
  # Robustness (issue 12, docs/robustness.md): resource limits, full disks (RLIMIT_FSIZE), and
  # training killed with SIGKILL at 10 random moments (scripts/train_kill.sh runs more).
  add_test(NAME cli_limits_full_disk COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/limits_cli_test.py ${PRODEB_CLI_RUN} ${_sample}
    ${CMAKE_CURRENT_BINARY_DIR}/cli_limits_full_disk)
  add_test(NAME cli_train_sigkill COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/train_kill_test.py ${PRODEB_CLI_RUN} ${_sample}
    ${CMAKE_CURRENT_BINARY_DIR}/cli_train_sigkill --trials 10)
  if(PRODEB_WITH_MPI)  # N processes give the one-process model and table (mpiexec from FindMPI)
    add_test(NAME cli_mpi COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/mpi_cli_test.py ${PRODEB_CLI_RUN} ${_sample}
      ${CMAKE_CURRENT_BINARY_DIR}/cli_mpi ${MPIEXEC_EXECUTABLE} 1 2 3)
    list(APPEND _mpi_tests cli_mpi=train,eval,selfcheck)
  endif()
  add_test(NAME cli_train_gan_crop COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=2
    "-DEXPECT_TEXT=--gan needs --crop to be a multiple of 8"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake train --images x --depths y --out m.pdnm --gan 0.05 --crop 100)
  add_test(NAME cli_train_blur_list_only COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DEXPECT_RC=2
    "-DEXPECT_TEXT=unknown option --subsurface-fraction"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake train --images x --depths y --out m.pdnm --blur random --subsurface-fraction 0.2)
  # What a new user meets (tools/contract_cli_test.py, one case a test): sizes as WxH, failed writes
  # to stdout, calibrate on the sample, one prefix per error line, option names in errors, --model
  # NAME in the build tree, suspicious inputs, score and compensate --report, the README's demo
  # figures, exit codes in every help.
  set(_contract_cases
    sizes_wxh=project,baseline,compensate,score stdout_failures=demo,baseline,score,project,stream calibrate_sample=calibrate
    one_prefix=compensate,project option_names=project model_by_name=compensate
    suspicious_inputs=project,baseline,compensate,eval score_command=demo,score,compensate readme_demo_figures=demo
    exit_codes_in_help=all)
  foreach(_entry ${_contract_cases})
    string(REPLACE "=" ";" _pair ${_entry})
    list(GET _pair 0 _case)
    list(GET _pair 1 _needs)
    add_test(NAME cli_contract_${_case} COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/contract_cli_test.py ${PRODEB_CLI_RUN}
      ${_sample} ${CMAKE_CURRENT_BINARY_DIR}/cli_contract_${_case} ${_case})
    list(APPEND _contract_tests cli_contract_${_case}=${_needs})
  endforeach()
  # The commands each test runs ("all": every one); with PRODEB_CLI_COMMANDS a test whose commands
  # are not all built is disabled (ctest lists it as such).
  set(_test_commands
    cli_selfcheck=selfcheck cli_demo=demo cli_missing_file=compensate cli_usage_error=compensate cli_project_blur=project
    cli_eval_blur=eval cli_blur_unknown=project cli_blur_stray_parameter=project cli_compensate_refine=compensate
    cli_compensate_scene_needs_refine=compensate cli_train_stop_resume=train cli_colour=all cli_stream=stream
    cli_matches_reference=project,compensate cli_limits_full_disk=project,compensate,train cli_train_sigkill=train
    cli_train_gan_crop=train cli_train_blur_list_only=train cli_compensate_precision=compensate cli_eval_precision_list=eval
    cli_precision_unknown=compensate cli_quantise=quantise cli_quantise_compensate=quantise,compensate cli_quantise_bad_out=quantise ${_mpi_tests} ${_contract_tests})
  foreach(_entry ${_test_commands})
    string(REPLACE "=" ";" _entry ${_entry})
    list(GET _entry 0 _test)
    list(GET _entry 1 _needs)
    if(_needs STREQUAL "all")
      set(_needs ${PRODEB_CLI_ALL_COMMANDS})
    else()
      string(REPLACE "," ";" _needs ${_needs})
    endif()
    foreach(_name ${_needs})
      if(TEST ${_test} AND NOT _name IN_LIST PRODEB_CLI_BUILT_COMMANDS)
        set_tests_properties(${_test} PROPERTIES DISABLED TRUE)
      endif()
    endforeach()
  endforeach()
endif()
