# ess-replay: arguments and exit codes; the job is ess::replay (modules/replay).
ess_add_app(replay SOURCES main.cpp DEPS ess::replay ess::io ess::common)
