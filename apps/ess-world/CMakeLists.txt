ess_add_app(world SOURCES main.cpp DEPS ess::pipeline ess::io ess::world ess::common)
