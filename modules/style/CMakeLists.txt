# Styles: rendering solids evaluated at each output time into drawing primitives (paper
# section 4), parameters from a JSON style file, and the ring buffer of video frames. Pure:
# a style is built from solids, frame sources and textures handed to it and opens no file.
cubist_module(style
  PUBLIC cubist::core cubist::draw cubist::solids cubist::volume
  PRIVATE TBB::tbb nlohmann_json::nlohmann_json)
