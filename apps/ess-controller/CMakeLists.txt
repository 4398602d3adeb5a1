ess_add_app(controller SOURCES main.cpp DEPS ess::nodes ess::common)
