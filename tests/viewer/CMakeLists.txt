# cubist view (apps/viewer): recorded interactions played back through the real window, its
# saved files, a screenshot against a baseline, and bad input. The window needs an X display:
# ctest runs the program under xvfb-run (scripts/setup installs it) with Mesa's llvmpipe.
add_executable(cubist_viewer_tests viewer_test.cpp viewer_sweep_test.cpp viewer_with_test.cpp)
# viewer_sweep_test.cpp builds its volume with tests/volume's analyticCube (the volume
# module's internal SlabBuilder)
target_include_directories(cubist_viewer_tests PRIVATE ${PROJECT_SOURCE_DIR}/modules/volume/src
                                                       ${PROJECT_SOURCE_DIR}/tests/volume)
target_link_libraries(cubist_viewer_tests PRIVATE cubist::viewer cubist::solids cubist::style cubist::output
                      VTK::IOXML VTK::CommonDataModel nlohmann_json::nlohmann_json cubist_test_support GTest::gtest_main)
target_compile_options(cubist_viewer_tests PRIVATE -Wall -Wextra -Wno-deprecated-declarations)
add_dependencies(cubist_viewer_tests cubist)
find_program(CUBIST_XVFB_RUN xvfb-run)
if(CUBIST_XVFB_RUN)
  add_test(NAME Viewer.UnderXvfb
    COMMAND ${CUBIST_XVFB_RUN} -a -s "-screen 0 1600x1000x24"
            env LIBGL_ALWAYS_SOFTWARE=1 CUBIST_PROGRESS=0 $<TARGET_FILE:cubist_viewer_tests>)
else()
  # without xvfb-run only the bad-input tests run; the window tests skip themselves
  add_test(NAME Viewer.NoDisplay COMMAND $<TARGET_FILE:cubist_viewer_tests>)
endif()
