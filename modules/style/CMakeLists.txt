# Styles: rendering solids evaluated at each output time into drawing primitives (paper
# section 4), parameters from a JSON style file, and the ring buffer of video frames. Pure:
# a style is built from solids, frame sources and textures handed to it and opens no file.
cubist_module(style
  PUBLIC cubist::core cubist::draw cubist::solids cubist::volume
  PRIVATE TBB::tbb nlohmann_json::nlohmann_json)
# Voronoi's chord loops over a tile's pixels vectorise only when comparisons may be
# if-converted (no floating-point exception flags are read anywhere; values are unchanged).
set_source_files_properties(src/voronoi.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
