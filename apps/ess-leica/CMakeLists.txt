ess_add_app(leica SOURCES main.cpp DEPS ess::nodes ess::common)
