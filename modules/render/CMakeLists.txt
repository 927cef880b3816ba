# The CPU back end: rasterises a draw list into a float image (TBB, deterministic). Uses only
# the draw module's primitives.
cubist_module(render
  PUBLIC cubist::core cubist::draw
  PRIVATE TBB::tbb)
