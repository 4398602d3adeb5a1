ess_add_app(offline SOURCES main.cpp DEPS ess::pipeline ess::common)
