# Drawing primitives (paper section 4's primitives as data): the draw list, textures and the
# built-in brushes. Depends on nothing but core's error types; both back ends use only it.
cubist_module(draw
  PUBLIC cubist::core)
