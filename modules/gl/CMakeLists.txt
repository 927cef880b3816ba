# The OpenGL back end: draws a draw list offscreen (EGL, or GLX under $DISPLAY) into the same
# float image as the CPU rasteriser. Uses only the draw module's primitives (and core's Image
# and error types, which draw's public interface carries). GL and EGL stay private: no GL
# header reaches a user of cubist/gl/renderer.h.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(X11)
set(_gl_libs ${OPENGL_opengl_LIBRARY} ${OPENGL_egl_LIBRARY})
if(X11_FOUND AND OPENGL_glx_LIBRARY)
  list(APPEND _gl_libs ${OPENGL_glx_LIBRARY} ${X11_X11_LIB})
  set(_gl_glx ON)
endif()
cubist_module(gl
  PUBLIC cubist::core cubist::draw
  PRIVATE ${_gl_libs})
target_include_directories(cubist_gl PRIVATE ${OPENGL_INCLUDE_DIR} ${OPENGL_EGL_INCLUDE_DIRS})
if(_gl_glx)
  target_compile_definitions(cubist_gl PRIVATE CUBIST_GL_HAVE_GLX)
  target_include_directories(cubist_gl PRIVATE ${X11_INCLUDE_DIR})
endif()
