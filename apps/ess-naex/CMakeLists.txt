# ess-naex: arguments and exit codes; the job is ess::naex_job (modules/naex_job).
ess_add_app(naex SOURCES main.cpp DEPS ess::naex_job ess::check_job ess::nodes ess::io ess::common)
