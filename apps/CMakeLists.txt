add_subdirectory(ess-world)
add_subdirectory(ess-bench)
