cubist_module(core PUBLIC Threads::Threads)
