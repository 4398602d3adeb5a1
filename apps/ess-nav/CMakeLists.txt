ess_add_app(nav SOURCES main.cpp DEPS ess::nodes ess::common)
