ess_add_app(report SOURCES main.cpp DEPS ess::mission_report ess::pipeline ess::common)
