# The OpenGL back end (modules/gl): primitives and whole styles against the CPU rasteriser,
# the context's failure path and `cubist render --backend gl`. EGL's surfaceless platform
# needs no display, so nothing here runs under xvfb.
cubist_test(cubist_gl_tests
  SOURCES primitives_test.cpp parity_test.cpp context_test.cpp
  LIBS cubist::gl cubist::render cubist::style cubist::pipeline cubist::solids cubist::volume)
target_include_directories(cubist_gl_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/style)
# context_test.cpp runs `cubist render --backend gl`.
add_dependencies(cubist_gl_tests cubist)
# The GLX fallback needs a display: the primitives again through GLX under Xvfb, where
# xvfb-run is installed (scripts/setup installs it).
find_program(CUBIST_XVFB_RUN xvfb-run)
if(CUBIST_XVFB_RUN)
  add_test(NAME GlGlx.PrimitivesUnderXvfb
    COMMAND ${CUBIST_XVFB_RUN} -a env CUBIST_GL_PLATFORM=glx $<TARGET_FILE:cubist_gl_tests>
            --gtest_filter=GlContext.*:GlPrimitives.*)
endif()
