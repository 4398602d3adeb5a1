ess_add_app(plan SOURCES main.cpp DEPS ess::pipeline ess::ess ess::raycast ess::io ess::world ess::common)
