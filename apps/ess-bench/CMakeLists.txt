ess_add_app(bench SOURCES main.cpp bench_raycast.cpp bench_pk.cpp DEPS ess::pipeline ess::ess ess::raycast ess::octomap ess::io ess::world ess::common)
