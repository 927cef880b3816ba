# The CPU back end: rasterises a style's draw list into a float image (TBB, deterministic).
cubist_module(render
  PUBLIC cubist::core cubist::style
  PRIVATE TBB::tbb)
