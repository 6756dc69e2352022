add_subdirectory(robot)
add_subdirectory(analysis)
add_subdirectory(launch)
add_subdirectory(cli)
# The cluster scripts and rgmt node end to end: shell tests over real processes.
add_subdirectory(cluster)
