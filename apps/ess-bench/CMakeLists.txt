ess_add_app(bench SOURCES main.cpp bench_raycast.cpp bench_pk.cpp bench_nbs_models.cpp bench_sim.cpp DEPS ess::pipeline ess::ess ess::raycast ess::sim ess::octomap ess::io ess::world ess::common)
