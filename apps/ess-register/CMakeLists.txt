ess_add_app(register SOURCES main.cpp DEPS ess::register_job ess::io ess::common)
