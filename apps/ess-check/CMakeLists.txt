# ess-check: arguments and exit codes; the job is ess::check_job (modules/check_job).
ess_add_app(check SOURCES main.cpp DEPS ess::check_job ess::io ess::common)
