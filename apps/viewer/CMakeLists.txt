# cubist_viewer: the viewer's model (no VTK: model.h) and its VTK window (window.h, VTK only in
# src/window.cpp), for `cubist view` and tests/viewer.
# Debian's VTK config imports every module's target; these are the ones the window uses.
# The rendering modules' link interfaces name X11, GLEW and Freetype targets; every target that
# links this static library (the cubist app, tests/viewer) needs them, so they are global.
find_package(X11 REQUIRED)
find_package(GLEW REQUIRED)
find_package(Freetype REQUIRED)
foreach(_t X11::X11 GLEW::GLEW Freetype::Freetype)
  if(TARGET ${_t})
    set_target_properties(${_t} PROPERTIES IMPORTED_GLOBAL TRUE)
  endif()
endforeach()
find_package(VTK REQUIRED COMPONENTS RenderingCore RenderingOpenGL2 RenderingAnnotation RenderingFreeType
             InteractionStyle InteractionWidgets IOImage FiltersSources)
add_library(cubist_viewer STATIC src/model.cpp src/window.cpp)
add_library(cubist::viewer ALIAS cubist_viewer)
target_include_directories(cubist_viewer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cubist_viewer
  PUBLIC cubist::pipeline cubist::style cubist::solids cubist::volume cubist::core
  PRIVATE cubist::gl nlohmann_json::nlohmann_json
          VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingAnnotation VTK::RenderingFreeType
          VTK::InteractionStyle VTK::InteractionWidgets VTK::IOImage VTK::FiltersSources X11::X11)
target_compile_options(cubist_viewer PRIVATE -Wall -Wextra -Wno-deprecated-declarations)
