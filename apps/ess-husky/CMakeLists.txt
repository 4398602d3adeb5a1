ess_add_app(husky SOURCES main.cpp DEPS ess::nodes ess::common)
