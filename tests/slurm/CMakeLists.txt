# Slurm, for real (issue 15): a single-node cluster of Debian's slurm-wlm on this machine runs
# scripts/submit's job array. Skipped (77) when not root or the packages are absent.
add_test(NAME Slurm.ArrayMatchesLocalRender
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:cubist> ${PROJECT_SOURCE_DIR})
set_tests_properties(Slurm.ArrayMatchesLocalRender PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 240 LABELS slurm ENVIRONMENT "CUBIST_PROGRESS=0")
# Any chunking gives the same frames: two --frames chunks against one run, per style (no Slurm).
add_test(NAME Slurm.ChunksMatchWhole
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/chunks_test.sh $<TARGET_FILE:cubist> ${PROJECT_SOURCE_DIR})
set_tests_properties(Slurm.ChunksMatchWhole PROPERTIES TIMEOUT 180 LABELS slurm ENVIRONMENT "CUBIST_PROGRESS=0")
