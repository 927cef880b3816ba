cubist_module(core PUBLIC Threads::Threads nlohmann_json::nlohmann_json)
