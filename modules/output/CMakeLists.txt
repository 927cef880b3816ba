# Image outputs: EXR (half/float, named channels), PNG previews, MP4 through OpenCV; frame
# sequences written atomically.
cubist_module(output
  PUBLIC cubist::core
  PRIVATE TBB::tbb ${OpenCV_LIBS} OpenEXR::OpenEXR)
target_include_directories(cubist_output PRIVATE ${OpenCV_INCLUDE_DIRS})
