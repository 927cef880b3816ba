# Derived fields of a cube (paper section 3.2): importance, stroke orientation, optical flow,
# and the 3D summed-area table; cached next to the cube.
cubist_module(analysis
  PUBLIC cubist::volume
  PRIVATE TBB::tbb ${OpenCV_LIBS} OpenVDB::openvdb)
target_include_directories(cubist_analysis PRIVATE ${OpenCV_INCLUDE_DIRS})
