# Styles: rendering solids evaluated at each output time into drawing primitives (paper
# section 4), parameters from a JSON style file, brush masks, video frames in a ring buffer,
# and scenes built from files (computing and caching only what a style needs).
cubist_module(style
  PUBLIC cubist::core cubist::solids
  PRIVATE cubist::volume cubist::analysis cubist::growth TBB::tbb ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
target_include_directories(cubist_style PRIVATE ${OpenCV_INCLUDE_DIRS})
