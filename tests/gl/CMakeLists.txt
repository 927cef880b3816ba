# The OpenGL back end (modules/gl): primitives and whole styles against the CPU rasteriser,
# the context's failure path and `cubist render --backend gl`. EGL's surfaceless platform
# needs no display, so nothing here runs under xvfb.
cubist_test(cubist_gl_tests
  SOURCES primitives_test.cpp parity_test.cpp
  LIBS cubist::gl cubist::render cubist::style cubist::pipeline cubist::solids cubist::volume)
target_include_directories(cubist_gl_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/style)
