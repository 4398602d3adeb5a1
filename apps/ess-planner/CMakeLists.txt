ess_add_app(planner SOURCES main.cpp DEPS ess::nodes ess::pipeline ess::common)
