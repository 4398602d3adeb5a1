add_subdirectory(common)
add_subdirectory(world)
add_subdirectory(io)
add_subdirectory(pipeline)
