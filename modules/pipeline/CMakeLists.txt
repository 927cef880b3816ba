# Everything that turns files into a scene and a scene into frames: assets, frame sources,
# the scene builder with its caches, recipes and the Player's frame loop.
cubist_module(pipeline
  PUBLIC cubist::core cubist::draw cubist::style cubist::solids cubist::volume
  PRIVATE cubist::analysis cubist::growth cubist::render TBB::tbb ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
target_include_directories(cubist_pipeline PRIVATE ${OpenCV_INCLUDE_DIRS})
