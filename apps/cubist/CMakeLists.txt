add_executable(cubist main.cpp cmd_ingest.cpp cmd_info.cpp cmd_slice.cpp cmd_analyze.cpp)
target_link_libraries(cubist PRIVATE cubist::volume cubist::analysis cubist::output CLI11::CLI11)
target_compile_options(cubist PRIVATE -Wall -Wextra)
