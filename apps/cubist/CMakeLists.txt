add_executable(cubist main.cpp cmd_ingest.cpp cmd_info.cpp cmd_slice.cpp)
target_link_libraries(cubist PRIVATE cubist::volume cubist::output CLI11::CLI11)
target_compile_options(cubist PRIVATE -Wall -Wextra)
