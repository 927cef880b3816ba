# Outputs: EXR (half/float, named channels), PNG previews, MP4 through OpenCV, frame
# sequences written atomically; rendering solids as VTK PolyData (.vtp).
cubist_module(output
  PUBLIC cubist::core cubist::solids cubist::volume
  PRIVATE TBB::tbb ${OpenCV_LIBS} OpenEXR::OpenEXR VTK::CommonCore VTK::CommonDataModel VTK::IOXML)
target_include_directories(cubist_output PRIVATE ${OpenCV_INCLUDE_DIRS})
