# The deploy runner's reference buffer alone (the live mocap stream's fuzz target links it).
add_library(rgmt_reference reference_stream.cc)
add_library(rgmt::reference ALIAS rgmt_reference)
target_link_libraries(rgmt_reference PUBLIC rgmt::sim rgmt::util)

# The policy against a reference: the control loop and the live stream source.
add_library(rgmt_robot policy_runner.cc stream_source.cc)
add_library(rgmt::robot ALIAS rgmt_robot)
target_link_libraries(rgmt_robot PUBLIC rgmt::reference rgmt::bus rgmt::env rgmt::metrics rgmt::nn
                      rgmt::protocol rgmt::sim rgmt::util)
