# SPDX-License-Identifier: MIT
# cmake -DEXE=prodeb -DDATA=DIR -DWORK=DIR -P colour_cli.cmake: colour end to end through the tool.
# A colour PNG in gives a colour PNG out (project, compensate in both colour modes, baseline),
# --colour grey gives a grey one, and the colour options' errors are clear.
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
set(_image ${DATA}/sample_colour.png)
set(_depth ${DATA}/sample_depth.png)

function(run_ok what)
  execute_process(COMMAND ${EXE} ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}): ${out}${err}")
  endif()
  set(LAST_OUTPUT "${out}${err}" PARENT_SCOPE)
endfunction()
# PNG colour type (byte 25 of the file): 0 grey, 2 RGB.
function(expect_png_type file type)
  file(READ ${file} hex OFFSET 25 LIMIT 1 HEX)
  if(NOT hex STREQUAL "0${type}")
    message(FATAL_ERROR "${file}: PNG colour type ${hex}, expected ${type}")
  endif()
endfunction()
function(run_fails what rc_expected text)
  execute_process(COMMAND ${EXE} ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(FIND "${err}" "${text}" at)
  if(NOT rc EQUAL rc_expected OR at EQUAL -1)
    message(FATAL_ERROR "${what}: expected exit ${rc_expected} and '${text}', got ${rc}: ${err}")
  endif()
endfunction()

run_ok("project, colour" project --image ${_image} --depth ${_depth} --channel-blur 0.8,1,1.3
  --colour-mixing 0.9,0.08,0.02,0.05,0.85,0.1,0.01,0.12,0.87 --clip --out ${WORK}/observed.png)
expect_png_type(${WORK}/observed.png 2)
if(NOT LAST_OUTPUT MATCHES "colour")
  message(FATAL_ERROR "project does not say it projected in colour: ${LAST_OUTPUT}")
endif()
foreach(mode per-channel luma)
  run_ok("compensate --colour ${mode}" compensate --target ${_image} --observed ${WORK}/observed.png --colour ${mode}
    --colour-mixing 0.9,0.08,0.02,0.05,0.85,0.1,0.01,0.12,0.87 --out ${WORK}/p_${mode}.png)
  expect_png_type(${WORK}/p_${mode}.png 2)
endforeach()
run_ok("compensate, auto" compensate --target ${_image} --observed ${WORK}/observed.png --out ${WORK}/p_auto.png)
expect_png_type(${WORK}/p_auto.png 2)
run_ok("compensate --colour grey" compensate --target ${_image} --observed ${WORK}/observed.png --colour grey --out ${WORK}/p_grey.png)
expect_png_type(${WORK}/p_grey.png 0)
run_ok("baseline, colour" baseline zhang-nayar --target ${_image} --depth ${_depth} --channel-blur 0.8,1,1.3 --iters 3 --out ${WORK}/zn.png)
expect_png_type(${WORK}/zn.png 2)
if(NOT LAST_OUTPUT MATCHES "3/3/3 iterations")
  message(FATAL_ERROR "baseline does not report three channels: ${LAST_OUTPUT}")
endif()
# Quality, not only the file type: three Zhang-Nayar iterations per channel are well above the
# uncompensated projection (about 24 dB on this scene).
string(REGEX MATCH "PSNR\\(F P, T'\\) = ([0-9.]+) dB" _m "${LAST_OUTPUT}")
if(NOT CMAKE_MATCH_1 OR CMAKE_MATCH_1 LESS 30)
  message(FATAL_ERROR "baseline's colour PSNR '${CMAKE_MATCH_1}' is below 30 dB: ${LAST_OUTPUT}")
endif()
run_ok("baseline with colour mixing" baseline zhang-nayar --target ${_image} --depth ${_depth} --iters 2
  --colour-mixing 0.9,0.08,0.02,0.05,0.85,0.1,0.01,0.12,0.87 --out ${WORK}/zn_mixing.png)
if(NOT LAST_OUTPUT MATCHES "outside the projector's gamut")
  message(FATAL_ERROR "baseline does not report the colours outside the gamut: ${LAST_OUTPUT}")
endif()
run_ok("baseline, luma" baseline wiener --target ${_image} --depth ${_depth} --colour luma --out ${WORK}/wiener_luma.pfm)
run_ok("project of P, colour" project --image ${WORK}/zn.png --depth ${_depth} --channel-blur 0.8,1,1.3 --out ${WORK}/seen.pfm)

run_fails("a singular mixing matrix" 2 "singular" compensate --target ${_image} --observed ${WORK}/observed.png
  --colour-mixing 1,0,0,1,0,0,0,0,1 --out ${WORK}/x.png)
run_fails("a short mixing matrix" 2 "expected 9 comma-separated numbers, got 3" project --image ${_image} --depth ${_depth}
  --colour-mixing 1,0,0 --out ${WORK}/x.png)
run_fails("mixing with --colour grey" 2 "need --colour luma or per-channel" baseline none --target ${_image} --depth ${_depth}
  --colour grey --channel-blur 1,1,2 --out ${WORK}/x.png)
run_fails("an unknown colour mode" 2 "unknown mode 'rgb'" baseline none --target ${_image} --depth ${_depth} --colour rgb --out ${WORK}/x.png)
run_fails("a negative channel blur" 2 "channel G" baseline none --target ${_image} --depth ${_depth} --channel-blur 1,-1,1 --out ${WORK}/x.png)
run_fails("a colour result to .pgm" 1 "a .pgm cannot hold" baseline none --target ${_image} --depth ${_depth} --out ${WORK}/x.pgm)
run_fails("a colour target with a grey observation" 1 "the target is colour but the observation is grey" compensate --target ${_image}
  --observed ${DATA}/sample_image.png --out ${WORK}/x.png)
if(EXISTS ${WORK}/x.png OR EXISTS ${WORK}/x.pgm)
  message(FATAL_ERROR "a failed command left an output file")
endif()
file(REMOVE_RECURSE "${WORK}")
