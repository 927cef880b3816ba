add_executable(cubist main.cpp cmd_ingest.cpp cmd_info.cpp cmd_slice.cpp cmd_analyze.cpp cmd_grow.cpp cmd_render.cpp cmd_cache.cpp cmd_view.cpp inputs.cpp planes.cpp cli_words.cpp)
target_link_libraries(cubist PRIVATE cubist::volume cubist::analysis cubist::solids cubist::growth cubist::style cubist::render cubist::gl cubist::output cubist::pipeline cubist::viewer CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(cubist PRIVATE -Wall -Wextra)
