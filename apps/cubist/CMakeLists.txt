# The cubist command in two halves (README "Layout", issue 16 item 4), one CLI:
#  - the executable `cubist` (main.cpp) links only what `cubist info` of a .vdb header or a
#    .cbs, and `cubist cache`, need: core, the .vdb reader and input kinds (volume), the cache
#    folders (analysis), the solids file, CLI11; with OpenVDB and TBB, about 20 shared
#    libraries. It runs those itself;
#  - every other command line is libcubist_commands.so's, beside it (every subcommand, VTK,
#    OpenCV, OpenGL, OpenEXR: about 310 libraries), which main.cpp dlopen()s.
# Only the archive members a program references are linked, and --as-needed drops the shared
# libraries that none of them uses: the modules stay single static libraries.
# What both halves compile: the app and its global options, info's options and printing, cache.
add_library(cubist_cli_common OBJECT cli_app.cpp info.cpp cmd_cache.cpp cli_words.cpp)
set_target_properties(cubist_cli_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(cubist_cli_common PRIVATE cubist::core cubist::volume cubist::analysis cubist::solids CLI11::CLI11)
target_compile_options(cubist_cli_common PRIVATE -Wall -Wextra)

add_library(cubist_commands MODULE commands_main.cpp cmd_ingest.cpp cmd_info.cpp cmd_slice.cpp cmd_analyze.cpp
            cmd_grow.cpp cmd_render.cpp cmd_view.cpp inputs.cpp planes.cpp
            $<TARGET_OBJECTS:cubist_cli_common>)
target_link_libraries(cubist_commands PRIVATE cubist::volume cubist::analysis cubist::solids cubist::growth cubist::style cubist::render cubist::gl cubist::output cubist::pipeline cubist::viewer CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(cubist_commands PRIVATE -Wall -Wextra)
# Hidden by default: the library's one entry is cubist_commands_main; every symbol it resolves at
# link time (an unresolved one is an error now, not when a command runs).
set_target_properties(cubist_commands PROPERTIES PREFIX "lib" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
if(NOT CUBIST_SANITIZE)
  target_link_options(cubist_commands PRIVATE LINKER:--no-undefined)
endif()
# The viewer's static library goes into the shared module: position-independent code.
set_target_properties(cubist_viewer PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(cubist main.cpp $<TARGET_OBJECTS:cubist_cli_common>)
target_link_libraries(cubist PRIVATE cubist::core cubist::volume cubist::analysis cubist::solids CLI11::CLI11 ${CMAKE_DL_LIBS})
target_link_options(cubist PRIVATE LINKER:--as-needed)
target_compile_options(cubist PRIVATE -Wall -Wextra)
# Where the build writes the heavy half: found there when the executable is copied elsewhere.
target_compile_definitions(cubist PRIVATE CUBIST_COMMANDS_BUILT="$<TARGET_FILE:cubist_commands>")
add_dependencies(cubist cubist_commands)
