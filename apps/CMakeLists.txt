add_subdirectory(ess-world)
add_subdirectory(ess-plan)
add_subdirectory(ess-offline)
add_subdirectory(ess-bench)
