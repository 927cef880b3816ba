# libFuzzer targets, one per parser of ours (scripts/fuzz builds and runs them). Each feeds
# arbitrary bytes to a pure parser: a cubist::Error is the expected answer to bad input;
# anything else (a crash, a sanitizer report, another exception, a large allocation) is a bug.
function(cubist_fuzzer NAME)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(${NAME} ${NAME}.cpp)
  target_link_libraries(${NAME} PRIVATE ${F_LIBS})
  target_compile_options(${NAME} PRIVATE -Wall -Wextra -Wno-deprecated-declarations)
  target_link_options(${NAME} PRIVATE -fsanitize=fuzzer)
endfunction()

cubist_fuzzer(fuzz_style LIBS cubist::style)
cubist_fuzzer(fuzz_lines LIBS cubist::solids)
cubist_fuzzer(fuzz_keys LIBS cubist::volume)
cubist_fuzzer(fuzz_cbs LIBS cubist::solids)
cubist_fuzzer(fuzz_raw LIBS cubist::volume)
cubist_fuzzer(fuzz_vdb_header LIBS cubist::volume)
cubist_fuzzer(fuzz_metaimage LIBS cubist::volume)
cubist_fuzzer(fuzz_vtk_headers LIBS cubist::volume)
