add_subdirectory(util)
add_subdirectory(config)
add_subdirectory(sim)
add_subdirectory(motion)
