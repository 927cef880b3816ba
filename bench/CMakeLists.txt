# Google Benchmark programs for the foundation's targets; scripts/bench builds and runs them
# and prints the tables (bench/tables.py). Speed is measured here, never asserted in tests.

# Generated inputs, process memory and the setup checks the programs share.
add_library(cubist_bench_common STATIC
  common/bench_env.cpp common/process_memory.cpp common/synthetic_video.cpp
  # The generated clip with known flow (issue 12), shared with the tests.
  ${PROJECT_SOURCE_DIR}/tests/support/static_clip.cpp)
target_include_directories(cubist_bench_common
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/support
  # SlabBuilder builds grids directly from frames, without files.
  PUBLIC ${PROJECT_SOURCE_DIR}/modules/volume/src
  PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(cubist_bench_common
  PUBLIC cubist::volume benchmark::benchmark TBB::tbb
  PRIVATE cubist::output ${OpenCV_LIBS})
target_compile_options(cubist_bench_common PRIVATE -Wall -Wextra -Wno-deprecated-declarations)

# Runs a child and reports its own peak RSS; links nothing but libc (see the file).
add_executable(bench_peak_rss tools/peak_rss.cpp)
target_compile_definitions(cubist_bench_common PRIVATE
  CUBIST_PEAK_RSS_TOOL="$<TARGET_FILE:bench_peak_rss>")
add_dependencies(cubist_bench_common bench_peak_rss)
# A .vdb's header read by OpenVDB alone: the peer of the light `cubist info` (light_bench.sh).
add_executable(bench_vdb_header tools/vdb_header.cpp)
target_link_libraries(bench_vdb_header PRIVATE OpenVDB::openvdb)

# cubist_bench(NAME [libraries...]): bench_NAME from NAME_bench.cpp.
function(cubist_bench NAME)
  add_executable(bench_${NAME} ${NAME}_bench.cpp)
  target_link_libraries(bench_${NAME} PRIVATE cubist_bench_common ${ARGN})
  target_compile_options(bench_${NAME} PRIVATE -Wall -Wextra -Wno-deprecated-declarations)
endfunction()

cubist_bench(ingest OpenEXR::OpenEXR ${OpenCV_LIBS})
target_include_directories(bench_ingest PRIVATE ${OpenCV_INCLUDE_DIRS})
cubist_bench(slice_vs_vtk VTK::ImagingCore VTK::CommonDataModel VTK::CommonCore)
vtk_module_autoinit(TARGETS bench_slice_vs_vtk MODULES VTK::ImagingCore VTK::CommonDataModel)
cubist_bench(interp)
cubist_bench(memory)
target_compile_definitions(bench_memory PRIVATE CUBIST_CLI="$<TARGET_FILE:cubist>")
add_dependencies(bench_memory cubist)
# How a long cube is stored for window reads (issue 15, item 4): one .vdb against a file a chunk.
cubist_bench(chunks cubist::volume)
cubist_bench(analysis cubist::analysis ${OpenCV_LIBS})
target_include_directories(bench_analysis PRIVATE ${OpenCV_INCLUDE_DIRS})
# The Sintel frames of the flow trade table are read from ../shared/data beside the tree.
target_compile_definitions(bench_analysis PRIVATE CUBIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
cubist_bench(solids cubist::solids cubist::analysis)
cubist_bench(growth cubist::growth)
# Iso-density adherence on scalar volumes (issue 14): data-samples/ and ../shared/data beside the tree.
cubist_bench(isodensity cubist::analysis cubist::growth cubist::volume)
target_compile_definitions(bench_isodensity PRIVATE CUBIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Against VTK's streamlines (issue 14): vtkStreamTracer and vtkEvenlySpacedStreamlines2D, a
# module only this benchmark links.
find_package(VTK COMPONENTS FiltersFlowPaths)
if(TARGET VTK::FiltersFlowPaths)
  cubist_bench(streamlines cubist::analysis cubist::growth cubist::volume VTK::FiltersFlowPaths VTK::CommonDataModel VTK::CommonCore)
  target_compile_definitions(bench_streamlines PRIVATE CUBIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  vtk_module_autoinit(TARGETS bench_streamlines MODULES VTK::FiltersFlowPaths VTK::CommonDataModel)
else()
  message(STATUS "VTK's FiltersFlowPaths is absent: bench_streamlines is not built")
endif()
cubist_bench(render cubist::pipeline cubist::style cubist::render cubist::solids cubist::analysis cubist::volume)
cubist_bench(coherence cubist::pipeline cubist::style cubist::render cubist::growth cubist::analysis cubist::solids cubist::volume)
target_compile_definitions(bench_coherence PRIVATE CUBIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The OpenGL back end against the CPU rasteriser on the same draw lists (issue 13).
cubist_bench(gl cubist::gl cubist::pipeline cubist::style cubist::render cubist::solids cubist::analysis cubist::volume)
