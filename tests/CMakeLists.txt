include(GoogleTest)

# cubist_test(NAME sources... LIBS libs...): one GoogleTest program per module.
function(cubist_test NAME)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${NAME} ${T_SOURCES})
  target_link_libraries(${NAME} PRIVATE ${T_LIBS} cubist_test_support GTest::gtest_main)
  target_compile_options(${NAME} PRIVATE -Wall -Wextra -Wno-deprecated-declarations)
  gtest_discover_tests(${NAME} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "CUBIST_PROGRESS=0")
endfunction()

add_library(cubist_test_support STATIC support/test_support.cpp support/static_clip.cpp)
target_include_directories(cubist_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support
                                                      ${OpenCV_INCLUDE_DIRS})
# static_clip.cpp builds its cube with the volume module's internal SlabBuilder.
target_include_directories(cubist_test_support PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src)
target_link_libraries(cubist_test_support PUBLIC cubist::core cubist::volume GTest::gtest ${OpenCV_LIBS} OpenEXR::OpenEXR)
target_compile_definitions(cubist_test_support PUBLIC
  CUBIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CUBIST_EXE="$<TARGET_FILE:cubist>")

cubist_test(cubist_core_tests
  SOURCES core/text_test.cpp core/srgb_test.cpp core/atomic_file_test.cpp core/progress_test.cpp
          core/input_file_test.cpp core/json_test.cpp core/cleanup_test.cpp core/memory_test.cpp
  LIBS cubist::core)
cubist_test(cubist_volume_tests
  SOURCES volume/io_test.cpp volume/io_volume_test.cpp volume/bad_input_test.cpp
          volume/plane_test.cpp volume/slice_test.cpp volume/hostile_volume_test.cpp
          volume/extremes_test.cpp volume/grid_readers_test.cpp volume/slice_exact_test.cpp
          volume/chunked_vdb_test.cpp
  LIBS cubist::volume cubist::output OpenEXR::OpenEXR TBB::tbb
       VTK::CommonCore VTK::CommonDataModel VTK::IOImage VTK::IOLegacy VTK::IOXML)
cubist_test(cubist_output_tests
  SOURCES output/writers_test.cpp output/solids_vtp_test.cpp output/extremes_test.cpp
  LIBS cubist::output OpenEXR::OpenEXR VTK::CommonCore VTK::CommonDataModel VTK::IOXML)
cubist_test(cubist_cli_tests
  SOURCES cli/cli_test.cpp cli/hostile_volume_cli_test.cpp cli/hostile_json_cli_test.cpp
          cli/output_safety_test.cpp cli/fault_test.cpp cli/full_disk_test.cpp cli/extremes_cli_test.cpp
          cli/golden_test.cpp cli/render_planes_test.cpp cli/short_clips_test.cpp
          cli/messages_test.cpp cli/volume_readers_cli_test.cpp cli/cache_cli_test.cpp cli/light_process_test.cpp
          cli/chunked_cli_test.cpp cli/streamed_attack_cli_test.cpp
          cli/compose_cli_test.cpp
          ${PROJECT_SOURCE_DIR}/apps/cubist/cli_words.cpp
  LIBS cubist::volume cubist::output cubist::solids cubist::analysis cubist::growth cubist::style cubist::pipeline
       OpenEXR::OpenEXR)
add_dependencies(cubist_cli_tests cubist)
# messages_test.cpp walks the command's table of library names and flags (apps/cubist/cli_words.h).
target_include_directories(cubist_cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/apps/cubist)
# The volume tests build analytic grids with the module's internal SlabBuilder.
target_include_directories(cubist_volume_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src)
cubist_test(cubist_analysis_tests
  SOURCES analysis/fields_test.cpp analysis/flow_test.cpp analysis/sat_test.cpp analysis/cache_test.cpp
          analysis/extremes_test.cpp analysis/flow_confidence_test.cpp analysis/cache_placement_test.cpp
          analysis/gaussian_blur_test.cpp analysis/streamed_fields_test.cpp
  LIBS cubist::analysis cubist::volume OpenVDB::openvdb ${OpenCV_LIBS})
target_include_directories(cubist_analysis_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src
                                                         ${PROJECT_SOURCE_DIR}/modules/analysis/src
                                                         ${PROJECT_SOURCE_DIR}/tests/volume)
cubist_test(cubist_solids_tests
  SOURCES solids/bspline_test.cpp solids/solids_file_test.cpp solids/kdtree_test.cpp solids/shards_test.cpp
          solids/hostile_solids_test.cpp solids/extremes_test.cpp solids/curve_geometry_test.cpp
  LIBS cubist::solids cubist::analysis cubist::volume OpenVDB::openvdb)
target_include_directories(cubist_solids_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src
                                                       ${PROJECT_SOURCE_DIR}/tests/volume)
cubist_test(cubist_growth_tests
  SOURCES growth/grower_test.cpp growth/extremes_test.cpp growth/still_test.cpp growth/streamed_test.cpp
  LIBS cubist::growth cubist::volume OpenVDB::openvdb)
target_include_directories(cubist_growth_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src
                                                       ${PROJECT_SOURCE_DIR}/tests/volume)
cubist_test(cubist_volume_growth_tests
  SOURCES volume_growth/isodensity_test.cpp volume_growth/kd_importance_test.cpp
  LIBS cubist::pipeline cubist::analysis cubist::growth cubist::volume OpenVDB::openvdb)
target_include_directories(cubist_volume_growth_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src
                                                              ${PROJECT_SOURCE_DIR}/tests/volume)
add_dependencies(cubist_volume_growth_tests cubist) # kd_importance_test.cpp runs cubist render
cubist_test(cubist_data_map_tests
  SOURCES data_map/data_map_test.cpp data_map/data_styles_test.cpp
  LIBS cubist::style cubist::pipeline cubist::volume OpenVDB::openvdb ${OpenCV_LIBS})
target_include_directories(cubist_data_map_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src
                                                         ${PROJECT_SOURCE_DIR}/tests/volume ${PROJECT_SOURCE_DIR}/tests/style)
add_dependencies(cubist_data_map_tests cubist)
cubist_test(cubist_world_tests
  SOURCES world/world_placement_test.cpp world/sweep_render_test.cpp
  LIBS cubist::pipeline cubist::output cubist::volume OpenVDB::openvdb VTK::IOXML VTK::CommonDataModel)
target_include_directories(cubist_world_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src ${PROJECT_SOURCE_DIR}/tests/volume)
add_dependencies(cubist_world_tests cubist)
cubist_test(cubist_style_tests
  SOURCES style/params_test.cpp style/styles_test.cpp style/hostile_params_test.cpp style/plane_cells_test.cpp style/plane_worms_test.cpp
  LIBS cubist::style cubist::pipeline cubist::solids cubist::volume OpenVDB::openvdb)
cubist_test(cubist_pipeline_tests
  SOURCES pipeline/recipes_test.cpp pipeline/compose_test.cpp
  LIBS cubist::pipeline cubist::solids cubist::volume cubist::analysis)
add_dependencies(cubist_pipeline_tests cubist)
# A window of frames against the whole clip (issue 15, item 1): fields, solids, frames.
cubist_test(cubist_window_tests
  SOURCES pipeline/window_test.cpp pipeline/windowed_style_test.cpp
  LIBS cubist::pipeline cubist::style cubist::render cubist::solids cubist::analysis cubist::volume OpenVDB::openvdb)
add_dependencies(cubist_window_tests cubist)
# Cache hits decided from headers (issue 15, item 2): analyze's and a cached render's reads.
cubist_test(cubist_cache_hit_tests
  SOURCES analysis/cache_hit_test.cpp
  LIBS cubist::pipeline cubist::analysis cubist::solids cubist::volume OpenVDB::openvdb)
target_include_directories(cubist_cache_hit_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src
                                                          ${PROJECT_SOURCE_DIR}/tests/volume)
add_dependencies(cubist_cache_hit_tests cubist)
cubist_test(cubist_render_tests
  SOURCES render/rasteriser_test.cpp render/coherence_test.cpp
  LIBS cubist::render cubist::style cubist::pipeline cubist::solids cubist::analysis cubist::growth cubist::volume TBB::tbb)
target_include_directories(cubist_render_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/style)
add_subdirectory(gl)
add_subdirectory(viewer)
add_subdirectory(slurm)
