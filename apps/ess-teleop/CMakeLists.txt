ess_add_app(teleop SOURCES main.cpp DEPS ess::nodes ess::common)
