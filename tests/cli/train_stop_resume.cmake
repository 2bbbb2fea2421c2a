# SPDX-License-Identifier: MIT
# cmake -DEXE=prodeb -DDATA=DIR -DWORK=DIR -P train_stop_resume.cmake: a training stopped with
# --stop-after and continued with --resume ends with the same model file, byte for byte, as the
# same training run in one go.
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
set(_common train --images "${DATA}" --depths "${DATA}" --width 8 --steps 6 --crop 32 --batch 2 --procedural 0.5
  --validation-every 0 --validation-samples 0 --checkpoint-every 100 --threads 2 --seed 5)
execute_process(COMMAND ${EXE} ${_common} --out "${WORK}/whole.pdnm" RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the uninterrupted run failed (${rc}): ${err}")
endif()
execute_process(COMMAND ${EXE} ${_common} --out "${WORK}/joined.pdnm" --stop-after 4 RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT err MATCHES "stopped at step 4 of 6")
  message(FATAL_ERROR "--stop-after 4 did not stop at step 4 (${rc}): ${err}")
endif()
file(SHA256 "${WORK}/whole.pdnm" _whole)
file(SHA256 "${WORK}/joined.pdnm" _partial)
if(_whole STREQUAL _partial)
  message(FATAL_ERROR "the model after 4 of 6 steps equals the finished one: the test cannot tell them apart")
endif()
execute_process(COMMAND ${EXE} ${_common} --out "${WORK}/joined.pdnm" --resume RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT err MATCHES "resumed from .* at step 4")
  message(FATAL_ERROR "--resume did not continue from step 4 (${rc}): ${err}")
endif()
file(SHA256 "${WORK}/joined.pdnm" _joined)
if(NOT _whole STREQUAL _joined)
  message(FATAL_ERROR "stopped at 4 and resumed: the model differs from the uninterrupted run's")
endif()
