ess_add_app(launch SOURCES main.cpp launcher.cpp DEPS ess::nodes ess::msgs ess::common)
