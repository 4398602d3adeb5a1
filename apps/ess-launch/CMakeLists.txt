ess_add_app(launch SOURCES main.cpp DEPS ess::launch ess::common)
