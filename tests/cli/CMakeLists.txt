# SPDX-License-Identifier: MIT
# The tool's tests (added from tools/CMakeLists.txt, whose variables they use: PRODEB_CLI_RUN runs
# the tool, through the emulator in a cross build): the main job, the built-in checks, and the error
# contract (a missing file is named, exit code 1; a usage error is 2). The library is tested by tests/.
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
# Blur families: project and eval take --blur; bad names and stray parameters are usage errors.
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
# Colour: colour in, colour out, in every image command; the colour options' errors.
add_test(NAME cli_colour COMMAND ${CMAKE_COMMAND} -DEXE=${PRODEB_CLI_RUN} -DDATA=${_sample}
  -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_colour -P ${CMAKE_CURRENT_SOURCE_DIR}/colour_cli.cmake)
# The frame stream: folder and raw modes, a short stdin, SIGKILL mid-stream.
add_test(NAME cli_stream COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stream_cli.sh ${PRODEB_CLI_RUN} ${PROJECT_SOURCE_DIR}
  ${CMAKE_CURRENT_BINARY_DIR}/cli_stream)
# A cross build's results against the host build's (PRODEB_REFERENCE_CLI: that build's tool).
if(PRODEB_REFERENCE_CLI)
  add_test(NAME cli_matches_reference COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/compare_builds.sh ${PRODEB_REFERENCE_CLI} ${PRODEB_CLI_RUN}
    ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_matches_reference)
endif()
# Robustness (docs/robustness.md): resource limits, full disks (RLIMIT_FSIZE), and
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
