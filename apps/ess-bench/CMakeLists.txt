ess_add_app(bench SOURCES main.cpp DEPS ess::pipeline ess::io ess::world ess::common)
