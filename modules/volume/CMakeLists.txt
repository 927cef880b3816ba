# Volumes as OpenVDB grids: the cube type, loaders (video, image and EXR sequences, .vdb, VTK
# image formats, SLC, VTK grids and PLOT3D resampled onto an image, raw), writers (.vdb, .vti),
# sampling and cutting planes. PLOT3D is VTK::IOParallel's, vtkResampleToImage VTK::FiltersCore's.
cubist_module(volume
  PUBLIC cubist::core OpenVDB::openvdb
  PRIVATE TBB::tbb ${OpenCV_LIBS} OpenEXR::OpenEXR nlohmann_json::nlohmann_json
          VTK::CommonCore VTK::CommonDataModel VTK::IOImage VTK::IOXML VTK::IOLegacy
          VTK::IOParallel VTK::FiltersCore)
target_include_directories(cubist_volume PRIVATE ${OpenCV_INCLUDE_DIRS})
# OpenVDB is public only through cubist/volume/vdb.h; the light headers do not include it.
# The light `cubist info` (apps/cubist/main.cpp) links this archive's .vdb reader and input
# kinds alone: io.cpp, io_vdb.cpp, frame_range.cpp, quiet_vdb.cpp, cube.cpp, precheck*.cpp and
# grid_builder.cpp name no OpenCV, VTK or OpenEXR symbol (loadCube and the loaders are in
# io_load.cpp and io_*.cpp). tests/cli/light_process_test.cpp fails when one does.
