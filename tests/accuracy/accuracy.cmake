# Accuracy on the real recordings of ../shared/data (gaitmap with motion capture, the x-io
# loops, the 152 ipol-gait foot recordings with annotated steps): scripts/accuracy.py runs
# gaitd-offline on each with the default settings (in parallel, a few seconds) and fails when
# a figure is worse than tests/accuracy/limits.json (docs/accuracy.md; `accuracy.py
# --write-limits FILE` writes new limits from a run). Skipped (77) when a data folder is not
# there. Debian's python3 first: the script needs its numpy.
find_program(GAITD_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(GAITD_PYTHON3 NAMES python3)
if(GAITD_PYTHON3)
  add_test(NAME accuracy.real_recordings
    COMMAND ${GAITD_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/accuracy.py
            --gaitd-offline $<TARGET_FILE:gaitd-offline> --skip-missing
            --check ${CMAKE_CURRENT_LIST_DIR}/limits.json)
  set_tests_properties(accuracy.real_recordings PROPERTIES
    LABELS "accuracy" SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
